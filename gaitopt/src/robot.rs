//! The robot a gait is optimized for: the built-in ERS-7 or a `--urdf` file kept whole (so that a session
//! resumes without the file), the plant's [`UrdfSource`] for it, and the gait problem whose constraint
//! geometry comes from it.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use plant::UrdfSource;
use serde::{Deserialize, Serialize};

use crate::gait::GaitProblem;

/// A robot description given with `--urdf`: where it was read from, and its text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UrdfFile {
    /// The file it was read from (for people: the text below is what is used).
    pub path: PathBuf,
    /// The URDF XML.
    pub text: String,
}

impl UrdfFile {
    /// Reads a URDF file (checked later, when the plant is built).
    pub fn read(path: &Path) -> Result<UrdfFile> {
        let text =
            crate::files::read_text(path, crate::files::URDF_LIMIT, "URDF").context("--urdf")?;
        Ok(UrdfFile {
            path: path.to_path_buf(),
            text,
        })
    }
}

/// The plant's robot description for an optional `--urdf` file (`None`: the built-in ERS-7).
pub fn urdf_source(urdf: Option<&UrdfFile>) -> UrdfSource {
    match urdf {
        None => UrdfSource::Ers7,
        Some(u) => UrdfSource::Text {
            label: u.path.clone(),
            text: u.text.as_str().into(),
        },
    }
}

/// The gait problem (constraint geometry from the robot's URDF) with the given bounds (empty: the
/// problem's own).
pub fn gait_problem(urdf: Option<&UrdfFile>, bounds: Vec<(f64, f64)>) -> Result<GaitProblem> {
    let source = urdf_source(urdf);
    let mut problem = match urdf {
        None => GaitProblem::default(),
        Some(_) => {
            let spec = source.load()?;
            GaitProblem::for_robot(&spec, &source.label().display().to_string())?
        }
    };
    if !bounds.is_empty() {
        problem.bounds = bounds;
    }
    Ok(problem)
}
