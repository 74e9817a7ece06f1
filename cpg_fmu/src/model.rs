//! The CPG as an FMU model: values addressed by value reference, the step, snapshots.
//!
//! This is the only file that knows both the variable table and the oscillators; the FMI glue
//! ([`crate::instance`], [`crate::fmi2`]) talks to it through the [`Model`] trait and knows nothing of Hopf.

use crate::cpg::{Cpg, CpgOutputs, N_LEGS};
use crate::model_description;
use crate::variables::{
    self, Kind, N_PARAMS, Quantity, VarType, params_from_values, start_values,
    step_size_from_values,
};

/// What the FMI glue needs from a model.
pub trait Model: Clone + Send {
    /// The GUID the model description carries.
    fn guid() -> String;
    /// The model at its start values.
    fn new() -> Self;
    /// The value reference of a Real parameter by name.
    fn parameter_vr(name: &str) -> Option<u32>;
    /// Sets a Real. `initializing` is true before `fmi2ExitInitializationMode`, when fixed parameters may
    /// change too. Errors are messages naming the variable.
    fn set_real(&mut self, vr: u32, value: f64, initializing: bool) -> Result<(), String>;
    /// Reads a Real.
    fn get_real(&self, vr: u32) -> Result<f64, String>;
    /// Sets a Boolean.
    fn set_boolean(&mut self, vr: u32, value: bool, initializing: bool) -> Result<(), String>;
    /// Reads a Boolean.
    fn get_boolean(&self, vr: u32) -> Result<bool, String>;
    /// Called at `fmi2ExitInitializationMode`: the parameters are final, compute the initial outputs.
    fn initialize(&mut self) -> Result<(), String>;
    /// Advances the model by `h` seconds (subdividing internally as it needs).
    fn do_step(&mut self, h: f64) -> Result<(), String>;
    /// A byte snapshot of the complete model (parameters and state).
    fn serialize(&self) -> Vec<u8>;
    /// Restores a snapshot made by [`Model::serialize`].
    fn deserialize(bytes: &[u8]) -> Result<Self, String>;
}

/// The CPG network behind the FMU's value references.
#[derive(Debug, Clone, PartialEq)]
pub struct CpgModel {
    values: [f64; N_PARAMS],
    cpg: Cpg,
    outputs: CpgOutputs,
}

const SNAPSHOT_MAGIC: &[u8; 8] = b"CPGFMU01";

impl CpgModel {
    fn rebuild(&mut self) -> Result<(), String> {
        let p = params_from_values(&self.values);
        p.validate()?;
        self.cpg = Cpg::new(p);
        self.outputs = self.cpg.outputs();
        Ok(())
    }

    fn step_size(&self) -> f64 {
        step_size_from_values(&self.values)
    }
}

fn check_finite(outputs: &CpgOutputs) -> Result<(), String> {
    for leg in 0..N_LEGS {
        if !outputs.hip[leg].is_finite() || !outputs.knee[leg].is_finite() {
            return Err(format!(
                "the oscillator state became non-finite (hip {}, knee {}): reduce step_size or alpha0",
                outputs.hip[leg], outputs.knee[leg]
            ));
        }
    }
    Ok(())
}

impl Model for CpgModel {
    fn guid() -> String {
        model_description::guid()
    }

    fn parameter_vr(name: &str) -> Option<u32> {
        variables::VARIABLES
            .iter()
            .find(|v| v.name == name && v.kind != Kind::Output && v.ty == VarType::Real)
            .map(|v| v.vr)
    }

    fn new() -> Self {
        let values = start_values();
        let cpg = Cpg::new(params_from_values(&values));
        let outputs = cpg.outputs();
        CpgModel {
            values,
            cpg,
            outputs,
        }
    }

    fn set_real(&mut self, vr: u32, value: f64, initializing: bool) -> Result<(), String> {
        let var = variables::lookup(vr, VarType::Real)
            .ok_or_else(|| format!("there is no Real variable with value reference {vr}"))?;
        match var.kind {
            Kind::Output => {
                return Err(format!(
                    "{} is an output: it cannot be set (only parameters can)",
                    var.name
                ));
            }
            Kind::Fixed if !initializing => {
                return Err(format!(
                    "{} is a fixed parameter: set it before fmi2ExitInitializationMode",
                    var.name
                ));
            }
            _ => {}
        }
        let (min, max) = (
            var.min.unwrap_or(f64::NEG_INFINITY),
            var.max.unwrap_or(f64::INFINITY),
        );
        if !(value >= min && value <= max) {
            return Err(format!(
                "{} = {value} is outside its range [{min}, {max}]{}",
                var.name,
                var.unit.map(|u| format!(" {u}")).unwrap_or_default()
            ));
        }
        self.values[vr as usize] = value;
        if !initializing {
            // A tunable parameter changed while stepping: the network moves on to the new cycle.
            let p = params_from_values(&self.values);
            p.validate()?;
            self.cpg.set_params(p);
            self.outputs = self.cpg.outputs();
        }
        Ok(())
    }

    fn get_real(&self, vr: u32) -> Result<f64, String> {
        let var = variables::lookup(vr, VarType::Real)
            .ok_or_else(|| format!("there is no Real variable with value reference {vr}"))?;
        Ok(match var.quantity {
            Quantity::Param(_) => self.values[vr as usize],
            Quantity::Hip(leg) => self.outputs.hip[leg],
            Quantity::Knee(leg) => self.outputs.knee[leg],
            Quantity::Stance(_) => unreachable!("stance flags are Booleans"),
        })
    }

    fn set_boolean(&mut self, vr: u32, _value: bool, _initializing: bool) -> Result<(), String> {
        match variables::lookup(vr, VarType::Boolean) {
            Some(var) => Err(format!("{} is an output: it cannot be set", var.name)),
            None => Err(format!(
                "there is no Boolean variable with value reference {vr}"
            )),
        }
    }

    fn get_boolean(&self, vr: u32) -> Result<bool, String> {
        match variables::lookup(vr, VarType::Boolean).map(|v| v.quantity) {
            Some(Quantity::Stance(leg)) => Ok(self.outputs.stance[leg]),
            _ => Err(format!(
                "there is no Boolean variable with value reference {vr}"
            )),
        }
    }

    fn initialize(&mut self) -> Result<(), String> {
        self.rebuild()
    }

    fn do_step(&mut self, h: f64) -> Result<(), String> {
        let dt = self.step_size();
        let ratio = h / dt;
        let whole = ratio.round();
        // A communication step that is a whole number of internal steps (within rounding) is taken as
        // exactly that many steps, so 10 ms steps give the same result as ten 1 ms steps.
        let (n, rest) = if (ratio - whole).abs() < 1e-6 {
            (whole as u64, 0.0)
        } else {
            let n = ratio.floor();
            (n as u64, h - n * dt)
        };
        for _ in 0..n {
            self.cpg.step(dt);
        }
        if rest > 0.0 {
            self.cpg.step(rest);
        }
        self.outputs = self.cpg.outputs();
        check_finite(&self.outputs)
    }

    fn serialize(&self) -> Vec<u8> {
        let (state, time) = self.cpg.state();
        let mut out = Vec::with_capacity(8 + 8 * (N_PARAMS + state.len() + 1));
        out.extend_from_slice(SNAPSHOT_MAGIC);
        for v in self.values.iter().chain(state.iter()).chain([time].iter()) {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }

    fn deserialize(bytes: &[u8]) -> Result<Self, String> {
        let n = N_PARAMS + 2 * N_LEGS + 1;
        if bytes.len() != 8 + 8 * n || &bytes[..8] != SNAPSHOT_MAGIC {
            return Err(format!(
                "not a serialized state of this FMU ({} bytes; expected {} starting with {:?})",
                bytes.len(),
                8 + 8 * n,
                std::str::from_utf8(SNAPSHOT_MAGIC).unwrap_or_default()
            ));
        }
        let mut floats = bytes[8..]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8-byte chunk")));
        let mut values = [0.0; N_PARAMS];
        for v in values.iter_mut() {
            *v = floats.next().unwrap_or(f64::NAN);
        }
        let mut state = [0.0; 2 * N_LEGS];
        for v in state.iter_mut() {
            *v = floats.next().unwrap_or(f64::NAN);
        }
        let time = floats.next().unwrap_or(f64::NAN);
        let p = params_from_values(&values);
        p.validate()?;
        let mut cpg = Cpg::new(p);
        cpg.set_state(&state, time);
        let outputs = cpg.outputs();
        Ok(CpgModel {
            values,
            cpg,
            outputs,
        })
    }
}

impl Default for CpgModel {
    fn default() -> Self {
        <CpgModel as Model>::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ten_millisecond_steps_equal_ten_one_millisecond_steps() {
        let mut a = CpgModel::new();
        let mut b = CpgModel::new();
        a.initialize().unwrap();
        b.initialize().unwrap();
        for _ in 0..100 {
            a.do_step(0.01).unwrap();
            for _ in 0..10 {
                b.do_step(0.001).unwrap();
            }
        }
        assert_eq!(a.get_real(20).unwrap(), b.get_real(20).unwrap());
    }

    #[test]
    fn range_and_causality_errors_name_the_variable() {
        let mut m = CpgModel::new();
        let e = m.set_real(0, 5000.0, true).unwrap_err();
        assert!(e.contains("muFL") && e.contains("3600"), "{e}");
        let e = m.set_real(20, 1.0, true).unwrap_err();
        assert!(e.contains("hip_FL") && e.contains("output"), "{e}");
        let e = m.set_real(7, 0.6, false).unwrap_err();
        assert!(e.contains("duty_factor") && e.contains("fixed"), "{e}");
        assert!(m.set_real(999, 1.0, true).unwrap_err().contains("999"));
        assert!(m.set_real(0, f64::NAN, true).is_err());
    }

    #[test]
    fn snapshot_round_trip() {
        let mut m = CpgModel::new();
        m.initialize().unwrap();
        m.do_step(0.5).unwrap();
        let bytes = m.serialize();
        let back = CpgModel::deserialize(&bytes).unwrap();
        assert_eq!(back, m);
        assert!(CpgModel::deserialize(&bytes[1..]).is_err());
    }
}
