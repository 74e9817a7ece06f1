//! `commander.fmu`: a small FMI 2.0 Co-Simulation FMU that sends `drive` and `turn` commands over time, the
//! way another tool's controller (a planner, a joystick, a mission script) would command `cpg.fmu` through
//! an SSP connection. It knows nothing of the CPG: two Real outputs with the units the CPG's inputs declare,
//! shaped by its parameters.
//!
//! - `drive` is `drive_from` until `ramp_start`, then a linear ramp to `drive_to` at `ramp_end`, then
//!   `drive_to`;
//! - `turn` is `turn_value` from `turn_start` until `turn_end`, 0 before and after.
//!
//! The defaults walk (drive 0.2) turning left (turn 0.5) from 1 to 5 s, then ramp the drive through the CPG's
//! walk-to-trot threshold (0.5, crossed at 7.5 s) between 6 and 9 s and trot straight on:
//! `target/fmu/transition.ssp` wires them into `cpg.fmu`, which drives `ers7.fmu`. (The turn comes in the walk
//! because the hand-tuned trot at a high drive does not follow the turn command: see README, "Turning".)
#![warn(missing_docs)]

use std::path::Path;

use fmi_export::{DefaultExperiment, Kind, Model, ModelInfo, UnitDef, VarType, Variable};

/// What a variable is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// A parameter, by its index in [`Commander::params`].
    Param(usize),
    /// The drive command (output).
    Drive,
    /// The turn command (output).
    Turn,
}

const S: [i32; 8] = [0, 0, 1, 0, 0, 0, 0, 0];

const fn param(
    name: &'static str,
    vr: u32,
    index: usize,
    unit: Option<&'static str>,
    start: f64,
    (min, max): (f64, f64),
    description: &'static str,
) -> Variable<Quantity> {
    Variable {
        name,
        vr,
        ty: VarType::Real,
        kind: Kind::Fixed,
        quantity: Quantity::Param(index),
        unit,
        start: Some(start),
        min: Some(min),
        max: Some(max),
        description,
    }
}

const fn output(
    name: &'static str,
    vr: u32,
    quantity: Quantity,
    description: &'static str,
) -> Variable<Quantity> {
    Variable {
        name,
        vr,
        ty: VarType::Real,
        kind: Kind::Output,
        quantity,
        unit: Some("1"),
        start: None,
        min: None,
        max: None,
        description,
    }
}

/// Number of parameters.
pub const N_PARAMS: usize = 8;

/// The variable table.
#[rustfmt::skip]
pub const VARIABLES: &[Variable<Quantity>] = &[
    param("drive_from", 0, 0, Some("1"), 0.2, (0.0, 1.0), "Drive before the ramp"),
    param("drive_to", 1, 1, Some("1"), 0.8, (0.0, 1.0), "Drive after the ramp"),
    param("ramp_start", 2, 2, Some("s"), 6.0, (0.0, 1e6), "Time the drive ramp starts"),
    param("ramp_end", 3, 3, Some("s"), 9.0, (0.0, 1e6), "Time the drive ramp ends (at or after ramp_start; equal: a step)"),
    param("turn_value", 4, 4, Some("1"), 0.5, (-1.0, 1.0), "Turn command from turn_start until turn_end (positive left)"),
    param("turn_start", 5, 5, Some("s"), 1.0, (0.0, 1e6), "Time the turn command starts"),
    param("turn_end", 7, 7, Some("s"), 5.0, (0.0, 1e6), "Time the turn command ends (back to 0)"),
    param("max_internal_steps", 6, 6, None, 1.0, (1.0, 1.0), "One doStep is one update of the commands (the export layer's step bound)"),
    output("drive", 10, Quantity::Drive, "Speed command for cpg.fmu's drive input"),
    output("turn", 11, Quantity::Turn, "Steering command for cpg.fmu's turn input"),
];

/// The commander's static description.
pub const INFO: ModelInfo<Quantity> = ModelInfo {
    model_name: "commander",
    model_identifier: "commander",
    description: "Sends drive and turn commands over time: a drive ramp and a turn step, shaped by its parameters",
    generation_tool: concat!("gaitfmu commander_fmu ", env!("CARGO_PKG_VERSION")),
    version: env!("CARGO_PKG_VERSION"),
    variables: VARIABLES,
    units: &[UnitDef::new("1", [0; 8], 1.0), UnitDef::new("s", S, 1.0)],
    enumerations: &[],
    default_experiment: DefaultExperiment {
        start_time: 0.0,
        stop_time: 14.0,
        step_size: 0.001,
    },
    can_get_and_set_state: false,
    can_serialize_state: false,
    max_steps_parameter: "max_internal_steps",
    outputs_depend_on_inputs: false,
};

/// The commander: its parameters and the time.
#[derive(Debug, Clone, PartialEq)]
pub struct Commander {
    params: [f64; N_PARAMS],
    time: f64,
}

impl Commander {
    fn starts() -> [f64; N_PARAMS] {
        let mut p = [0.0; N_PARAMS];
        for v in VARIABLES {
            if let Quantity::Param(i) = v.quantity {
                p[i] = v.start.unwrap_or(0.0);
            }
        }
        p
    }

    /// The parameter values, in table order.
    pub fn params(&self) -> &[f64; N_PARAMS] {
        &self.params
    }

    /// The drive at time `t`.
    pub fn drive(&self, t: f64) -> f64 {
        let [from, to, start, end, ..] = self.params;
        if t < start {
            from
        } else if t >= end {
            to
        } else {
            from + (to - from) * (t - start) / (end - start)
        }
    }

    /// The turn at time `t`.
    pub fn turn(&self, t: f64) -> f64 {
        if t >= self.params[5] && t < self.params[7] {
            self.params[4]
        } else {
            0.0
        }
    }
}

impl Model for Commander {
    type Quantity = Quantity;
    type State = ();
    const INFO: ModelInfo<Quantity> = INFO;

    fn new(_resources: Option<&Path>) -> Result<Self, String> {
        Ok(Commander {
            params: Self::starts(),
            time: 0.0,
        })
    }

    fn reset(&mut self) -> Result<(), String> {
        *self = Commander {
            params: Self::starts(),
            time: 0.0,
        };
        Ok(())
    }

    fn get_real(&self, var: &Variable<Quantity>) -> f64 {
        match var.quantity {
            Quantity::Param(i) => self.params[i],
            Quantity::Drive => self.drive(self.time),
            Quantity::Turn => self.turn(self.time),
        }
    }

    fn set_real(
        &mut self,
        var: &Variable<Quantity>,
        value: f64,
        _initializing: bool,
    ) -> Result<(), String> {
        match var.quantity {
            Quantity::Param(i) => {
                self.params[i] = value;
                Ok(())
            }
            _ => Err(format!("{} cannot be set", var.name)),
        }
    }

    fn initialize(&mut self) -> Result<(), String> {
        if self.params[3] < self.params[2] {
            return Err(format!(
                "ramp_end ({} s) is before ramp_start ({} s): the ramp must end at or after its start",
                self.params[3], self.params[2]
            ));
        }
        self.time = 0.0;
        Ok(())
    }

    fn internal_steps(&self, _h: f64) -> f64 {
        1.0
    }

    fn do_step(&mut self, h: f64) -> Result<(), String> {
        self.time += h;
        Ok(())
    }
}

fmi_export::export_fmi2!(crate::Commander);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_consistent() {
        fmi_export::variables::check_table(&INFO).unwrap();
    }

    #[test]
    fn a_ramp_and_a_step() {
        let c = Commander::new(None).unwrap();
        assert_eq!(
            [0.0, 6.0, 7.5, 9.0, 20.0].map(|t| c.drive(t)),
            [0.2, 0.2, 0.5, 0.8, 0.8]
        );
        assert_eq!(
            [0.999, 1.0, 4.999, 5.0].map(|t| c.turn(t)),
            [0.0, 0.5, 0.5, 0.0]
        );
        let mut step = c.clone();
        step.params[3] = 6.0;
        assert_eq!([5.999, 6.0].map(|t| step.drive(t)), [0.2, 0.8]);
        step.params[3] = 2.0;
        assert!(step.initialize().unwrap_err().contains("ramp_end"));
    }
}
