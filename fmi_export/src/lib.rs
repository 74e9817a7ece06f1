//! The FMI 2.0 Co-Simulation export layer of gaitfmu, written once: every FMU of the project is a model and a
//! variable table on it (the pattern of the FMI Reference FMUs: shared glue, small models).
//!
//! Rooms, from the model out to the C ABI:
//! - [`variables`]: the vocabulary of a variable table and the static [`ModelInfo`] of an FMU;
//! - [`model`]: the [`Model`] trait a model implements (values by variable, initialize, step, states);
//! - [`model_description`]: `modelDescription.xml` generated from the table; the GUID is its hash;
//! - [`start_values`]: start values read from the shipped `modelDescription.xml` and `resources/`;
//! - [`instance`]: the FMI 2.0 state machine, checks of every value set, time, logging, limits on the work
//!   of one call, FMU states owned by their instance and serialized with a version, GUID and checksum;
//! - [`fmi2`]: the 34 functions, thin and `unsafe`, generic over the model; [`export_fmi2!`] makes them the
//!   unmangled `extern "C"` symbols of one model's shared library.
#![warn(missing_docs)]

pub mod fmi2;
pub mod instance;
pub mod model;
pub mod model_description;
pub mod start_values;
pub mod variables;

pub use instance::{Instance, Logger, Snapshot, State, Status};
pub use model::Model;
pub use variables::{
    DefaultExperiment, EnumType, Kind, LOG_CATEGORIES, ModelInfo, UnitDef, VarType, Variable,
};

/// Checks that every Real parameter and input of a model lies within its declared range and every Real
/// value is finite: what a deserialized state must satisfy before it is accepted (like `fmi2SetReal` input).
pub fn check_values<M: Model>(model: &M) -> Result<(), String> {
    for var in M::INFO.variables {
        match var.ty {
            VarType::Real => {
                let v = model.get_real(var);
                if var.kind == Kind::Output {
                    if !v.is_finite() {
                        return Err(format!("{} = {v} is not finite", var.name));
                    }
                } else {
                    variables::check_set(var, v, true)?;
                }
            }
            VarType::Integer | VarType::Enumeration(_) if var.kind != Kind::Output => {
                variables::check_set(var, model.get_integer(var) as f64, true)?;
            }
            _ => {}
        }
    }
    Ok(())
}
