//! The CPG as an FMU model: values addressed by variable, the step, states.
//!
//! This is the only file that knows both the variable table and the oscillators; the FMI glue
//! ([`fmi_export`]) talks to it through the [`Model`] trait, has checked every value against the table before
//! it arrives here, and knows nothing of Hopf.

use std::path::Path;

use crate::cpg::{Cpg, CpgOutputs, N_STATE};
use crate::legs::N_LEGS;
use crate::model_description::INFO;
use crate::variables::{
    Input, N_PARAMS, Param, Quantity, Variable, input_value, max_internal_steps_from_values,
    params_from_values, set_input, start_inputs, start_values, step_size_from_values,
};
use fmi_export::{Model, ModelInfo};

/// The CPG network behind the FMU's value references.
#[derive(Debug, Clone, PartialEq)]
pub struct CpgModel {
    /// Parameter values, indexed by [`Param::index`].
    values: [f64; N_PARAMS],
    cpg: Cpg,
    outputs: CpgOutputs,
}

/// Format of serialized states: version 2 added the commands and the gait control's state.
const SNAPSHOT_MAGIC: &[u8; 8] = b"CPGFMU02";

/// The commands in serialized states, in this order.
const INPUTS: [Input; 3] = [Input::Drive, Input::Turn, Input::GaitCommand];

impl CpgModel {
    fn rebuild(&mut self) -> Result<(), String> {
        let p = params_from_values(&self.values);
        p.validate()?;
        self.cpg = Cpg::with_inputs(p, *self.cpg.inputs());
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

    fn param_of(var: &Variable) -> Option<Param> {
        match var.quantity {
            Quantity::Param(p) => Some(p),
            _ => None,
        }
    }

    /// Stores a parameter or an input value (already checked against the table).
    fn set_value(&mut self, var: &Variable, value: f64, initializing: bool) -> Result<(), String> {
        match var.quantity {
            Quantity::Param(param) => {
                let mut values = self.values;
                values[param.index()] = value;
                if !initializing {
                    // A tunable parameter changed while stepping: the network moves on to the new cycle
                    // (checked before anything is stored, so a refused value changes nothing).
                    let p = params_from_values(&values);
                    p.validate()?;
                    self.cpg.set_params(p);
                }
                self.values = values;
            }
            Quantity::Input(input) => {
                let mut c = *self.cpg.inputs();
                set_input(&mut c, input, value);
                self.cpg.set_inputs(c);
            }
            _ => return Err(format!("{} cannot be set", var.name)),
        }
        self.outputs = self.cpg.outputs();
        Ok(())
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
        let cpg = Cpg::with_inputs(params_from_values(&values), start_inputs());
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
        self.set_value(var, value, initializing)
    }

    fn get_real(&self, var: &Variable) -> f64 {
        match var.quantity {
            Quantity::Param(p) => self.values[p.index()],
            Quantity::Input(i) => input_value(self.cpg.inputs(), i),
            Quantity::Hip(leg) => self.outputs.hip[leg],
            Quantity::Knee(leg) => self.outputs.knee[leg],
            Quantity::Phase(leg) => self.outputs.phase[leg],
            Quantity::GaitTransition => self.outputs.transition,
            Quantity::Stance(_) | Quantity::GaitActive => f64::NAN,
        }
    }

    fn get_integer(&self, var: &Variable) -> i32 {
        match var.quantity {
            Quantity::GaitActive => self.outputs.gait.value(),
            Quantity::Input(i) => input_value(self.cpg.inputs(), i) as i32,
            _ => Self::param_of(var).map_or(0, |p| self.values[p.index()] as i32),
        }
    }

    fn set_integer(
        &mut self,
        var: &Variable,
        value: i32,
        initializing: bool,
    ) -> Result<(), String> {
        self.set_value(var, f64::from(value), initializing)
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
        // A step that diverges leaves the network where it was: the outputs (which can still be read after
        // the failed step) and a state got, serialized and restored afterwards (fmi2GetFMUstate) are those of
        // the last good communication point, never non-finite numbers. `Cpg` is plain data: no allocation.
        let last_good = self.cpg.clone();
        for _ in 0..n {
            self.cpg.step(dt);
        }
        if rest > 0.0 {
            self.cpg.step(rest);
        }
        let outputs = self.cpg.outputs();
        if let Err(e) = check_finite(&outputs) {
            self.cpg = last_good;
            return Err(e);
        }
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
        let inputs = INPUTS.map(|i| input_value(state.cpg.inputs(), i));
        out.extend_from_slice(SNAPSHOT_MAGIC);
        for v in state.values.iter().chain(&inputs).chain(&state.cpg.state()) {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }

    fn deserialize_state(bytes: &[u8]) -> Result<CpgModel, String> {
        let n = N_PARAMS + INPUTS.len() + N_STATE;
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
        let mut inputs = start_inputs();
        for i in INPUTS {
            let v = floats.next().unwrap_or(f64::NAN);
            if !v.is_finite() || (i == Input::GaitCommand && v.fract() != 0.0) {
                return Err(format!(
                    "serialized FMU state has an invalid {i:?} command ({v})"
                ));
            }
            set_input(&mut inputs, i, v);
        }
        let mut state = [0.0; N_STATE];
        for v in state.iter_mut() {
            *v = floats.next().unwrap_or(f64::NAN);
        }
        // Every parameter and input within its declared range (step_size > 0 among them), like fmi2SetReal.
        let mut m = CpgModel {
            values,
            ..Self::at_start()
        };
        m.cpg.set_inputs(inputs);
        fmi_export::check_values(&m)?;
        let p = params_from_values(&values);
        p.validate()?;
        m.cpg = Cpg::with_inputs(p, inputs);
        m.cpg.set_state(&state)?;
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
