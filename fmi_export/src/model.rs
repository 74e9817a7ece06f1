//! What the export layer needs from a model: values by variable, initialization, the step, reset, and
//! (optionally) FMU states with a byte form.
//!
//! The layer has already checked every value it hands over (type, causality, variability, state, range,
//! finiteness; see [`crate::variables::check_set`]), so a model only stores and computes. A model holds no
//! global state: everything lives in `Self`, one value per instance.

use std::path::Path;

use crate::variables::{ModelInfo, Variable};

/// A model exported as an FMI 2.0 Co-Simulation FMU by [`crate::export_fmi2!`].
pub trait Model: Send + Sized + 'static {
    /// The model's own name for what a variable is (the `quantity` column of its table).
    type Quantity: Copy + PartialEq + std::fmt::Debug + Send + Sync + 'static;

    /// A complete copy of the model's changeable data (an `fmi2FMUstate`); `()` when the model has none
    /// (then [`ModelInfo::can_get_and_set_state`] is false).
    type State: Send + 'static;

    /// The FMU's static description: identifier, variable table, units, default experiment, capabilities.
    const INFO: ModelInfo<Self::Quantity>;

    /// The model at its compiled start values. `resources` is the FMU's extracted `resources/` folder when
    /// the host named one that exists (a model may load data files from it).
    fn new(resources: Option<&Path>) -> Result<Self, String>;

    /// Back to the compiled start values and the initial state (`fmi2Reset`; the layer then applies the
    /// start values the FMU was shipped with again).
    fn reset(&mut self) -> Result<(), String>;

    /// Reads a Real variable (parameter, input or output).
    fn get_real(&self, var: &Variable<Self::Quantity>) -> f64;

    /// Sets a Real parameter or input (already checked). `initializing` is true before
    /// `fmi2ExitInitializationMode`.
    fn set_real(
        &mut self,
        var: &Variable<Self::Quantity>,
        value: f64,
        initializing: bool,
    ) -> Result<(), String>;

    /// Reads an Integer or Enumeration variable.
    fn get_integer(&self, var: &Variable<Self::Quantity>) -> i32 {
        let _ = var;
        0
    }

    /// Sets an Integer or Enumeration parameter or input (already checked).
    fn set_integer(
        &mut self,
        var: &Variable<Self::Quantity>,
        value: i32,
        initializing: bool,
    ) -> Result<(), String> {
        let _ = (value, initializing);
        Err(format!("{} cannot be set", var.name))
    }

    /// Reads a Boolean variable.
    fn get_boolean(&self, var: &Variable<Self::Quantity>) -> bool {
        let _ = var;
        false
    }

    /// Sets a Boolean parameter or input (already checked).
    fn set_boolean(
        &mut self,
        var: &Variable<Self::Quantity>,
        value: bool,
        initializing: bool,
    ) -> Result<(), String> {
        let _ = (value, initializing);
        Err(format!("{} cannot be set", var.name))
    }

    /// Called at `fmi2ExitInitializationMode`: the parameters are final, compute the initial outputs.
    fn initialize(&mut self) -> Result<(), String>;

    /// How many internal steps a communication step of `h` seconds takes (the layer refuses a step that needs
    /// more than the model's `max_internal_steps` parameter allows, before it starts). May be fractional or
    /// infinite; never loops.
    fn internal_steps(&self, h: f64) -> f64;

    /// Checks a communication step before it is taken (e.g. a model with a fixed internal step refuses one
    /// that is not a multiple of it). An error is returned to the master as `fmi2Error` and leaves the
    /// instance as it was.
    fn check_step(&self, h: f64) -> Result<(), String> {
        let _ = h;
        Ok(())
    }

    /// Advances the model by `h` seconds. An error moves the instance to "step failed".
    fn do_step(&mut self, h: f64) -> Result<(), String>;

    /// A copy of the complete model (`fmi2GetFMUstate`). Only called when
    /// [`ModelInfo::can_get_and_set_state`] is true.
    fn get_state(&self) -> Result<Self::State, String> {
        Err("this FMU cannot save its state".into())
    }

    /// Restores a copy made by [`Model::get_state`] or [`Model::deserialize_state`].
    fn set_state(&mut self, state: &Self::State) -> Result<(), String> {
        let _ = state;
        Err("this FMU cannot restore a state".into())
    }

    /// Appends the byte form of a state to `out` (`fmi2SerializeFMUstate`). Only called when
    /// [`ModelInfo::can_serialize_state`] is true.
    fn serialize_state(state: &Self::State, out: &mut Vec<u8>) {
        let _ = (state, out);
    }

    /// Rebuilds a state from [`Model::serialize_state`]'s bytes, checking everything a hostile buffer could
    /// break: lengths, ranges and finiteness of every variable ([`crate::check_values`] helps), internal
    /// invariants such as a positive step size. The layer has checked the envelope (format version, GUID,
    /// checksum) already.
    fn deserialize_state(bytes: &[u8]) -> Result<Self::State, String> {
        let _ = bytes;
        Err("this FMU cannot deserialize FMU states".into())
    }
}
