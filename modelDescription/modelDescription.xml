<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="cpg" guid="{2bb758d3-0133-0560-e953-75fbebe91530}" description="Central Pattern Generator for a quadruped crawl: four coupled Hopf oscillators driving the hips and knees of a Sony AIBO ERS-7" author="gaitfmu" version="0.1.0" generationTool="gaitfmu cpg_fmu 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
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
  </UnitDefinitions>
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
    <ScalarVariable name="omega_sw" valueReference="6" description="Swing frequency; period = 4 pi / omega_sw at duty factor 0.75" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" start="6" min="1" max="12"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="duty_factor" valueReference="7" description="Fraction of the period each leg is in stance" causality="parameter" variability="fixed" initial="exact">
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
    <ScalarVariable name="coupling" valueReference="10" description="Strength of the coupling that locks the crawl sequence FL-HR-FR-HL" causality="parameter" variability="fixed" initial="exact">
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
    <ScalarVariable name="hip_FL" valueReference="20" description="Fore left hip (J1) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="hip_FR" valueReference="21" description="Fore right hip (J1) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="hip_HL" valueReference="22" description="Hind left hip (J1) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="hip_HR" valueReference="23" description="Hind right hip (J1) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="knee_FL" valueReference="24" description="Fore left knee (J3) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="knee_FR" valueReference="25" description="Fore right knee (J3) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="knee_HL" valueReference="26" description="Hind left knee (J3) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="knee_HR" valueReference="27" description="Hind right knee (J3) set point" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="stance_FL" valueReference="30" description="Fore left leg in stance" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="stance_FR" valueReference="31" description="Fore right leg in stance" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="stance_HL" valueReference="32" description="Hind left leg in stance" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="stance_HR" valueReference="33" description="Hind right leg in stance" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
