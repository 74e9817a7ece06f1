//! The CPG as an FMU model: values addressed by variable, the step, states.
//!
//! This is the only file that knows both the variable table and the oscillators; the FMI glue
//! ([`fmi_export`]) talks to it through the [`Model`] trait, has checked every value against the table before
//! it arrives here, and knows nothing of Hopf.

use std::path::Path;

use crate::cpg::{Cpg, CpgOutputs, N_LEGS};
use crate::model_description::INFO;
use crate::variables::{
    N_PARAMS, Quantity, Variable, max_internal_steps_from_values, params_from_values, start_values,
    step_size_from_values,
};
use fmi_export::{Model, ModelInfo};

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

    /// The bound on internal steps per `fmi2DoStep`.
    pub fn max_internal_steps(&self) -> f64 {
        max_internal_steps_from_values(&self.values)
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

impl CpgModel {
    /// The model at its compiled start values.
    pub fn at_start() -> Self {
        let values = start_values();
        let cpg = Cpg::new(params_from_values(&values));
        let outputs = cpg.outputs();
        CpgModel {
            values,
            cpg,
            outputs,
        }
    }
}

impl Model for CpgModel {
    type Quantity = Quantity;
    type State = CpgModel;
    const INFO: ModelInfo<Quantity> = INFO;

    fn new(_resources: Option<&Path>) -> Result<Self, String> {
        Ok(Self::at_start())
    }

    fn reset(&mut self) -> Result<(), String> {
        *self = Self::at_start();
        Ok(())
    }

    fn set_real(&mut self, var: &Variable, value: f64, initializing: bool) -> Result<(), String> {
        let mut values = self.values;
        values[var.vr as usize] = value;
        if !initializing {
            // A tunable parameter changed while stepping: the network moves on to the new cycle (checked
            // before anything is stored, so a refused value changes nothing).
            let p = params_from_values(&values);
            p.validate()?;
            self.cpg.set_params(p);
            self.outputs = self.cpg.outputs();
        }
        self.values = values;
        Ok(())
    }

    fn get_real(&self, var: &Variable) -> f64 {
        match var.quantity {
            Quantity::Param(_) => self.values[var.vr as usize],
            Quantity::Hip(leg) => self.outputs.hip[leg],
            Quantity::Knee(leg) => self.outputs.knee[leg],
            Quantity::Stance(_) => f64::NAN,
        }
    }

    fn get_boolean(&self, var: &Variable) -> bool {
        match var.quantity {
            Quantity::Stance(leg) => self.outputs.stance[leg],
            _ => false,
        }
    }

    fn initialize(&mut self) -> Result<(), String> {
        self.rebuild()
    }

    fn internal_steps(&self, h: f64) -> f64 {
        (h / self.step_size()).ceil()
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
        let outputs = self.cpg.outputs();
        check_finite(&outputs)?;
        // Only finite outputs are published: after a step that diverged (the instance is then in the error
        // state, where the outputs can still be read) they stay those of the last good communication point.
        self.outputs = outputs;
        Ok(())
    }

    fn get_state(&self) -> Result<CpgModel, String> {
        Ok(self.clone())
    }

    fn set_state(&mut self, state: &CpgModel) -> Result<(), String> {
        *self = state.clone();
        Ok(())
    }

    fn serialize_state(state: &CpgModel, out: &mut Vec<u8>) {
        let (osc, time) = state.cpg.state();
        out.extend_from_slice(SNAPSHOT_MAGIC);
        for v in state.values.iter().chain(osc.iter()).chain([time].iter()) {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }

    fn deserialize_state(bytes: &[u8]) -> Result<CpgModel, String> {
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
        let mut osc = [0.0; 2 * N_LEGS];
        for v in osc.iter_mut() {
            *v = floats.next().unwrap_or(f64::NAN);
        }
        let time = floats.next().unwrap_or(f64::NAN);
        if !osc.iter().chain([time].iter()).all(|v| v.is_finite()) {
            return Err("serialized FMU state has a non-finite oscillator state".into());
        }
        // Every parameter within its declared range (step_size > 0 among them), like fmi2SetReal input.
        let mut m = CpgModel {
            values,
            ..Self::at_start()
        };
        fmi_export::check_values(&m)?;
        let p = params_from_values(&values);
        p.validate()?;
        m.cpg = Cpg::new(p);
        m.cpg.set_state(&osc, time);
        m.outputs = m.cpg.outputs();
        check_finite(&m.outputs)?;
        Ok(m)
    }
}

impl Default for CpgModel {
    fn default() -> Self {
        Self::at_start()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::VARIABLES;

    fn var(name: &str) -> &'static Variable {
        VARIABLES.iter().find(|v| v.name == name).unwrap()
    }

    #[test]
    fn ten_millisecond_steps_equal_ten_one_millisecond_steps() {
        let mut a = CpgModel::at_start();
        let mut b = CpgModel::at_start();
        a.initialize().unwrap();
        b.initialize().unwrap();
        for _ in 0..100 {
            a.do_step(0.01).unwrap();
            for _ in 0..10 {
                b.do_step(0.001).unwrap();
            }
        }
        assert_eq!(a.get_real(var("hip_FL")), b.get_real(var("hip_FL")));
    }

    #[test]
    fn range_and_causality_errors_name_the_variable() {
        use fmi_export::variables::check_set;
        let e = check_set(var("muFL"), 5000.0, true).unwrap_err();
        assert!(e.contains("muFL") && e.contains("3600"), "{e}");
        let e = check_set(var("hip_FL"), 1.0, true).unwrap_err();
        assert!(e.contains("hip_FL") && e.contains("output"), "{e}");
        let e = check_set(var("duty_factor"), 0.6, false).unwrap_err();
        assert!(e.contains("duty_factor") && e.contains("fixed"), "{e}");
        assert!(check_set(var("muFL"), f64::NAN, true).is_err());
    }

    #[test]
    fn snapshot_round_trip() {
        let mut m = CpgModel::at_start();
        m.initialize().unwrap();
        m.do_step(0.5).unwrap();
        let mut bytes = vec![];
        CpgModel::serialize_state(&m, &mut bytes);
        let back = CpgModel::deserialize_state(&bytes).unwrap();
        assert_eq!(back, m);
        assert!(CpgModel::deserialize_state(&bytes[1..]).is_err());
    }

    #[test]
    fn a_state_with_a_parameter_out_of_range_is_refused() {
        let m = CpgModel::at_start();
        let mut bytes = vec![];
        CpgModel::serialize_state(&m, &mut bytes);
        // step_size (value reference 12) = 0 would make every later fmi2DoStep loop forever.
        let at = 8 + 8 * 12;
        bytes[at..at + 8].copy_from_slice(&0.0f64.to_le_bytes());
        let e = CpgModel::deserialize_state(&bytes).unwrap_err();
        assert!(e.contains("step_size"), "{e}");
        // muFL = 2.2e-308, below its minimum 1e-4.
        CpgModel::serialize_state(&m, &mut bytes);
        let mut b2 = bytes[bytes.len() / 2..].to_vec();
        b2.clear();
        let mut fresh = vec![];
        CpgModel::serialize_state(&m, &mut fresh);
        fresh[8..16].copy_from_slice(&2.2e-308f64.to_le_bytes());
        let e = CpgModel::deserialize_state(&fresh).unwrap_err();
        assert!(e.contains("muFL"), "{e}");
    }
}
