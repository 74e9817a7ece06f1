<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="cpg" guid="{f3d71954-38cb-dc03-4296-9a67f8ffb310}" description="Central Pattern Generator for quadruped gaits (walk/crawl, trot, pace, bound): four coupled Hopf oscillators driving the hips and knees of a Sony AIBO ERS-7, steered by drive, turn and gait commands" author="gaitfmu" version="0.1.0" generationTool="gaitfmu cpg_fmu 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="cpg" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="deg">
      <BaseUnit rad="1" factor="0.017453292519943295"/>
    </Unit>
    <Unit name="deg2">
      <BaseUnit rad="2" factor="0.00030461741978670857"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Gait" description="The gaits of the CPG: each a set of lift-off delays and a duty factor">
      <Enumeration>
        <Item name="walk" value="1" description="Lateral-sequence walk FL-HR-FR-HL, legs a quarter cycle apart, duty factor 0.75: the paper's crawl (the default)"/>
        <Item name="trot" value="2" description="Trot: diagonal pairs FL+HR and FR+HL half a cycle apart, duty factor 0.5"/>
        <Item name="pace" value="3" description="Pace: lateral pairs FL+HL and FR+HR half a cycle apart, duty factor 0.5"/>
        <Item name="bound" value="4" description="Bound: fore pair FL+FR and hind pair HL+HR half a cycle apart, duty factor 0.5"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Calls that fail: wrong state, bad arguments, values out of range (always logged)"/>
    <Category name="logStatusWarning" description="Calls that succeed with a warning"/>
    <Category name="logCalls" description="Every fmi2 function call with its arguments"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="12" stepSize="0.001"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="muFL" valueReference="0" description="Fore hips: amplitude squared (amplitude = sqrt(muFL))" causality="parameter" variability="tunable" initial="exact">
      <Real unit="deg2" start="225" min="0.0001" max="3600"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="muHL" valueReference="1" description="Hind hips: amplitude squared" causality="parameter" variability="tunable" initial="exact">
      <Real unit="deg2" start="225" min="0.0001" max="3600"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="OFL" valueReference="2" description="Fore hips: offset (J1 angle, positive swings the paw forward)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="deg" start="-5" min="-40" max="20"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="OHL" valueReference="3" description="Hind hips: offset (J1 angle, positive swings the paw backward)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="deg" start="5" min="-20" max="40"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="KFL" valueReference="4" description="Fore knees: stance angle (J3)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="deg" start="30" min="-30" max="127"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="KHL" valueReference="5" description="Hind knees: stance angle (J3)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="deg" start="30" min="5" max="127"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="omega_sw" valueReference="6" description="Swing frequency at zero drive; period = 4 pi / omega_sw at duty factor 0.75" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" start="6" min="1" max="12"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="duty_factor" valueReference="7" description="Fraction of the period each leg is in stance in the walk (the crawl)" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.75" min="0.05" max="0.95"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="alpha0" valueReference="8" description="Amplitude convergence rate: alpha = alpha0 / mu" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1/s" start="5" min="0.01" max="100"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="b0" valueReference="9" description="Steepness of the stance/swing frequency switch: b = b0 / sqrt(mu)" causality="parameter" variability="fixed" initial="exact">
      <Real start="100" min="1" max="1000"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="coupling" valueReference="10" description="Strength of the coupling that locks the gait's phase relations (at zero drive; it scales with the drive's frequency factor)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1/s" start="1" min="0" max="50"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="knee_swing_lift" valueReference="11" description="Extra knee flexion at mid-swing" causality="parameter" variability="fixed" initial="exact">
      <Real unit="deg" start="25" min="0" max="90"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="step_size" valueReference="12" description="Internal explicit Euler step; doStep subdivides each communication step into steps of this size" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.001" min="0.000001" max="0.1"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="max_internal_steps" valueReference="13" description="Largest number of internal steps one fmi2DoStep may take; a longer step is refused with an error instead of blocking the master" causality="parameter" variability="fixed" initial="exact">
      <Real start="10000000" min="1" max="1000000000000"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="gait" valueReference="39" description="The gait the network starts in, locked: 1 = walk (the crawl), 2 = trot, 3 = pace, 4 = bound" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="Gait" start="1" min="1" max="4"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="duty_factor_trot" valueReference="40" description="Fraction of the period each leg is in stance in the trot" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.5" min="0.05" max="0.95"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="duty_factor_pace" valueReference="41" description="Fraction of the period each leg is in stance in the pace" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.5" min="0.05" max="0.95"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="duty_factor_bound" valueReference="42" description="Fraction of the period each leg is in stance in the bound" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.5" min="0.05" max="0.95"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="transition_cycles" valueReference="43" description="Gait cycles over which a gait switch moves the phase relations and the duty factor to the new gait's (0: at once, the coupling alone)" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.5" min="0" max="10"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="transition_coupling" valueReference="44" description="Coupling during a gait transition, per gait cycle: k = max(coupling, transition_coupling / period) until the legs settle to the new gait" causality="parameter" variability="fixed" initial="exact">
      <Real start="6" min="0" max="50"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="drive_frequency_gain" valueReference="45" description="Relative increase of the swing frequency (and the coupling) per unit drive: omega = omega_sw (1 + gain drive)" causality="parameter" variability="fixed" initial="exact">
      <Real start="1" min="0" max="3"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="drive_amplitude_gain" valueReference="46" description="Relative increase of the hip amplitudes per unit drive: amplitude = sqrt(mu) (1 + gain drive)" causality="parameter" variability="fixed" initial="exact">
      <Real start="0" min="0" max="3"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="drive_walk_to_trot" valueReference="47" description="The walk switches to a trot when the drive rises to this value" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.5" min="0" max="1"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="drive_hysteresis" valueReference="48" description="The trot switches back to a walk when the drive falls below drive_walk_to_trot - drive_hysteresis" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.1" min="0" max="1"/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="turn_amplitude_gain" valueReference="49" description="Hip amplitude asymmetry per unit turn: left legs times (1 - gain turn), right legs times (1 + gain turn)" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.5" min="0" max="0.95"/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="turn_offset_gain" valueReference="50" description="Hip offset shift per unit turn: the left paws' strokes move forward, the right ones' backward, by gain turn" causality="parameter" variability="fixed" initial="exact">
      <Real unit="deg" start="0" min="-30" max="30"/>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="drive" valueReference="60" description="Speed command (brainstem-like drive): raises frequency and amplitude, switches walk -&gt; trot at drive_walk_to_trot and back below drive_walk_to_trot - drive_hysteresis" causality="input" variability="continuous">
      <Real unit="1" start="0" min="0" max="1"/>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="turn" valueReference="61" description="Steering command: positive turns left (counterclockwise seen from above), negative right" causality="input" variability="continuous">
      <Real unit="1" start="0" min="-1" max="1"/>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="gait_command" valueReference="62" description="0: the drive chooses the gait; 1..4 (walk, trot, pace, bound): switch to that gait and hold it" causality="input" variability="discrete">
      <Integer start="0" min="0" max="4"/>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="hip_FL" valueReference="20" description="Fore left hip (J1) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="hip_FR" valueReference="21" description="Fore right hip (J1) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 32 -->
    <ScalarVariable name="hip_HL" valueReference="22" description="Hind left hip (J1) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 33 -->
    <ScalarVariable name="hip_HR" valueReference="23" description="Hind right hip (J1) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 34 -->
    <ScalarVariable name="knee_FL" valueReference="24" description="Fore left knee (J3) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 35 -->
    <ScalarVariable name="knee_FR" valueReference="25" description="Fore right knee (J3) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 36 -->
    <ScalarVariable name="knee_HL" valueReference="26" description="Hind left knee (J3) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 37 -->
    <ScalarVariable name="knee_HR" valueReference="27" description="Hind right knee (J3) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 38 -->
    <ScalarVariable name="stance_FL" valueReference="30" description="Fore left leg in stance" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 39 -->
    <ScalarVariable name="stance_FR" valueReference="31" description="Fore right leg in stance" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 40 -->
    <ScalarVariable name="stance_HL" valueReference="32" description="Hind left leg in stance" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 41 -->
    <ScalarVariable name="stance_HR" valueReference="33" description="Hind right leg in stance" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 42 -->
    <ScalarVariable name="phase_FL" valueReference="70" description="Fore left leg's phase in its gait cycle: 0 at touch-down, 2 pi duty factor at lift-off, 2 pi at the next touch-down" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 43 -->
    <ScalarVariable name="phase_FR" valueReference="71" description="Fore right leg's phase in its gait cycle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 44 -->
    <ScalarVariable name="phase_HL" valueReference="72" description="Hind left leg's phase in its gait cycle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 45 -->
    <ScalarVariable name="phase_HR" valueReference="73" description="Hind right leg's phase in its gait cycle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 46 -->
    <ScalarVariable name="gait_transition" valueReference="74" description="Progress of the latest gait transition: 0 when it is commanded, 1 once the relations are the new gait's (1 too before any)" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- index 47 -->
    <ScalarVariable name="gait_active" valueReference="75" description="The gait the network is in, or moving to since the last switch" causality="output" variability="discrete" initial="calculated">
      <Enumeration declaredType="Gait"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
