//! What `modelDescription.xml` says about the CPG FMU, beyond its variable table; the XML itself is rendered
//! by the export layer ([`fmi_export::model_description`]) from [`INFO`].

use crate::variables::{ENUMERATIONS, Quantity, UNITS, VARIABLES};
use fmi_export::{DefaultExperiment, ModelInfo};

/// The FMU's model identifier: the binary is `binaries/linux64/cpg.so`.
pub const MODEL_IDENTIFIER: &str = "cpg";

/// Default experiment: 12 s at 1 ms communication steps, the paper's evaluation.
pub const DEFAULT_STOP_TIME: f64 = 12.0;
/// Default communication step (s).
pub const DEFAULT_COMMUNICATION_STEP: f64 = 1e-3;

/// The CPG FMU's static description.
pub const INFO: ModelInfo<Quantity> = ModelInfo {
    model_name: "cpg",
    model_identifier: MODEL_IDENTIFIER,
    description: "Central Pattern Generator for quadruped gaits (walk/crawl, trot, pace, bound): four coupled Hopf \
                  oscillators driving the hips and knees of a Sony AIBO ERS-7, steered by drive, turn and gait \
                  commands",
    generation_tool: concat!("gaitfmu cpg_fmu ", env!("CARGO_PKG_VERSION")),
    version: env!("CARGO_PKG_VERSION"),
    variables: VARIABLES,
    units: UNITS,
    enumerations: ENUMERATIONS,
    default_experiment: DefaultExperiment {
        start_time: 0.0,
        stop_time: DEFAULT_STOP_TIME,
        step_size: DEFAULT_COMMUNICATION_STEP,
    },
    can_get_and_set_state: true,
    can_serialize_state: true,
    max_steps_parameter: "max_internal_steps",
    outputs_depend_on_inputs: true,
};

/// The GUID: a hash of the whole model description (see [`fmi_export::model_description::guid`]).
pub fn guid() -> String {
    fmi_export::model_description::guid(&INFO)
}

/// The complete `modelDescription.xml`.
pub fn xml() -> String {
    fmi_export::model_description::xml(&INFO)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn committed_model_description_is_the_generated_one() {
        let committed = include_str!("../../modelDescription/modelDescription.xml");
        assert!(
            committed == xml(),
            "modelDescription/modelDescription.xml is out of date with cpg_fmu/src/variables.rs: \
             run `cargo xtask fmu` to regenerate it"
        );
    }

    #[test]
    fn guid_is_stable_and_well_formed() {
        let g = guid();
        assert_eq!(g, guid());
        assert_eq!(g.len(), 38);
        assert!(g.starts_with('{') && g.ends_with('}'));
        assert!(xml().contains(&format!(r#"guid="{g}""#)));
    }

    #[test]
    fn the_table_is_consistent() {
        fmi_export::variables::check_table(&INFO).unwrap();
    }

    #[test]
    fn starts_of_the_generated_description_are_the_table_start_values() {
        let starts = fmi_export::start_values::real_parameter_starts(&xml()).unwrap();
        let table: Vec<(u32, f64)> = VARIABLES
            .iter()
            .filter(|v| {
                matches!(v.kind, fmi_export::Kind::Tunable | fmi_export::Kind::Fixed)
                    && v.ty == fmi_export::VarType::Real
            })
            .map(|v| (v.vr, v.start.unwrap()))
            .collect();
        assert_eq!(starts, table);
    }
}
