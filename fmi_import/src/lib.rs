//! `fmi_import`: an FMI 2.0 Co-Simulation importer and, in [`ssp`], a generic SSP 1.0 system master built on
//! it. It knows nothing of robots: the co-simulation loop with the plant is the `cosim` crate.
//!
//! [`Fmu::open`] unpacks an `.fmu` archive into a private temporary folder (rejecting entries that would
//! escape it), parses `modelDescription.xml` into a plain [`ModelDescription`], loads
//! `binaries/linux64/<modelIdentifier>.so` and resolves every fmi2 function up front. [`Fmu::instantiate`]
//! gives a safe [`Instance`] (one per worker thread, `Send`) whose methods check every `fmi2Status`: warnings
//! go to the `log` crate, discard/error/fatal become [`FmiError::Status`] carrying the text the FMU logged.
//!
//! The temporary folder and the shared library live as long as the last `Arc<Fmu>` and the last
//! [`Instance`] made from it.
//!
//! ```no_run
//! use fmi_import::Fmu;
//!
//! # fn main() -> Result<(), fmi_import::FmiError> {
//! let fmu = Fmu::open("target/fmu/cpg.fmu")?;
//! let md = fmu.model_description();
//! let hip = md.require_variable("hip_FL")?;
//! let (to_rad, offset) = md.si_factor(hip)?; // deg -> rad: (0.01745..., 0)
//! let vrs = [hip.value_reference];
//! let mut inst = fmu.instantiate("worker-0")?;
//! inst.setup_experiment(None, 0.0, None)?;
//! inst.set_real_by_name("muFL", 900.0)?;
//! inst.enter_initialization_mode()?;
//! inst.exit_initialization_mode()?;
//! let mut out = [0.0];
//! for k in 0..12_000 {
//!     inst.do_step(k as f64 * 1e-3, 1e-3)?;
//!     inst.get_real(&vrs, &mut out)?;
//!     let _angle_rad = to_rad * out[0] + offset;
//! }
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

mod archive;
pub mod current_call;
mod error;
mod instance;
mod library;
mod model_description;
pub mod ssp;
mod xml_edit;

use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use archive::{DEFAULT_MAX_EXTRACTED_BYTES, write_with_start_values};
pub use error::{FmiError, FmiStatus};
pub use instance::{FmuState, Instance};
pub use model_description::{
    BaseUnit, Causality, CoSimulation, DefaultExperiment, EnumerationItem, Initial, LogCategory,
    ModelDescription, ModelStructure, ScalarVariable, SimpleType, StartValue, Unit, Unknown,
    Variability, VariableType,
};

use library::Library;
pub use library::REQUIRED_SYMBOLS;

/// Options for [`Fmu::open_with`].
#[derive(Debug, Clone)]
pub struct OpenOptions {
    /// Folder in which the private extraction folder is created; `None` = the system temporary folder
    /// (`$TMPDIR` or `/tmp`).
    pub temp_root: Option<PathBuf>,
    /// Upper bound on the total number of bytes extracted from the archive.
    pub max_extracted_bytes: u64,
}

impl Default for OpenOptions {
    fn default() -> Self {
        OpenOptions {
            temp_root: None,
            max_extracted_bytes: DEFAULT_MAX_EXTRACTED_BYTES,
        }
    }
}

/// A loaded FMI 2.0 Co-Simulation FMU: its extracted files, parsed model description and shared library.
///
/// Shared between instances through `Arc<Fmu>`; the temporary folder is removed when the last `Arc<Fmu>`
/// (each [`Instance`] holds one) is dropped.
pub struct Fmu {
    // Field order matters: the library is unloaded before the folder holding it is removed.
    library: Library,
    model_description: ModelDescription,
    co_simulation: CoSimulation,
    archive_path: PathBuf,
    resource_uri: String,
    dir: tempfile::TempDir,
}

impl std::fmt::Debug for Fmu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fmu")
            .field("archive", &self.archive_path)
            .field("model_name", &self.model_description.model_name)
            .field("extracted_to", &self.dir.path())
            .finish()
    }
}

impl Fmu {
    /// Opens an FMU archive with default [`OpenOptions`] (system temporary folder, 1 GiB extraction bound).
    pub fn open(path: impl AsRef<Path>) -> Result<Arc<Fmu>, FmiError> {
        Self::open_with(path, &OpenOptions::default())
    }

    /// Opens an FMU archive: safe unzip, parse and check `modelDescription.xml` (fmiVersion 2.0, a
    /// CoSimulation element), load `binaries/linux64/<modelIdentifier>.so` and resolve all fmi2 functions.
    pub fn open_with(path: impl AsRef<Path>, options: &OpenOptions) -> Result<Arc<Fmu>, FmiError> {
        let archive_path = path.as_ref().to_path_buf();
        let dir = archive::extract(&archive_path, options)?;
        let md_path = dir.path().join("modelDescription.xml");
        if !md_path.is_file() {
            return Err(FmiError::MissingModelDescription {
                archive: archive_path,
            });
        }
        let xml = std::fs::read_to_string(&md_path).map_err(|source| FmiError::Io {
            path: md_path.clone(),
            source,
        })?;
        let model_description = ModelDescription::parse(&xml)?;
        let co_simulation =
            model_description
                .co_simulation
                .clone()
                .ok_or_else(|| FmiError::NoCoSimulation {
                    archive: archive_path.clone(),
                    model_exchange: model_description.model_exchange,
                })?;
        let relative = format!("binaries/linux64/{}.so", co_simulation.model_identifier);
        let binary = dir.path().join(&relative);
        if !binary.is_file() {
            return Err(FmiError::MissingBinary {
                archive: archive_path,
                expected: relative,
            });
        }
        let library = Library::load(&binary)?;
        let resources = dir.path().join("resources");
        let resource_uri = file_uri(&resources);
        Ok(Arc::new(Fmu {
            library,
            model_description,
            co_simulation,
            archive_path,
            resource_uri,
            dir,
        }))
    }

    /// The parsed `modelDescription.xml`.
    pub fn model_description(&self) -> &ModelDescription {
        &self.model_description
    }

    /// The CoSimulation capabilities (present: [`Fmu::open`] rejects FMUs without them).
    pub fn co_simulation(&self) -> &CoSimulation {
        &self.co_simulation
    }

    /// The folder the archive was extracted to (removed when the last `Arc<Fmu>` is dropped).
    pub fn extracted_dir(&self) -> &Path {
        self.dir.path()
    }

    /// The `file://` URI of the extracted `resources/` folder passed to `fmi2Instantiate`.
    pub fn resource_uri(&self) -> &str {
        &self.resource_uri
    }

    /// The archive this FMU was opened from.
    pub fn archive_path(&self) -> &Path {
        &self.archive_path
    }

    /// Creates a Co-Simulation instance (`visible = false`, `loggingOn = false`: the FMU still reports
    /// warnings and errors through the logger) whose messages go to the `log` crate.
    pub fn instantiate(self: &Arc<Self>, instance_name: &str) -> Result<Instance, FmiError> {
        Instance::new(Arc::clone(self), instance_name, false)
    }

    /// Like [`Fmu::instantiate`], choosing `loggingOn` (debug logging of the FMU, can be verbose).
    pub fn instantiate_with_logging(
        self: &Arc<Self>,
        instance_name: &str,
        logging_on: bool,
    ) -> Result<Instance, FmiError> {
        Instance::new(Arc::clone(self), instance_name, logging_on)
    }

    pub(crate) fn library(&self) -> &Library {
        &self.library
    }
}

/// Percent-encodes a local path as a `file://` URI (RFC 8089, `file:///abs/path`).
fn file_uri(path: &Path) -> String {
    use std::os::unix::ffi::OsStrExt;
    let mut uri = String::from("file://");
    for &b in path.as_os_str().as_bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            uri.push(b as char);
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
    uri
}

/// Unpacks a zip archive into a new private temporary folder with the checks [`Fmu::open`] applies
/// (no `../`, no absolute paths, no links, no duplicate entries, bounded size); the folder is removed
/// when the returned handle is dropped. The SSP master ([`crate::ssp`]) unpacks `.ssp` files with it.
pub fn extract_archive(
    path: impl AsRef<Path>,
    options: &OpenOptions,
) -> Result<tempfile::TempDir, FmiError> {
    archive::extract(path.as_ref(), options)
}

/// Index of the first value that is NaN or infinite, for masters that must reject such FMU outputs
/// (report it with [`FmiError::NonFinite`]).
pub fn first_non_finite(values: &[f64]) -> Option<usize> {
    values.iter().position(|v| !v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uri_escapes_spaces_and_keeps_slashes() {
        assert_eq!(
            file_uri(Path::new("/tmp/a b/resources")),
            "file:///tmp/a%20b/resources"
        );
    }

    #[test]
    fn first_non_finite_finds_nan_and_inf() {
        assert_eq!(first_non_finite(&[0.0, 1.0]), None);
        assert_eq!(first_non_finite(&[0.0, f64::NAN, 1.0]), Some(1));
        assert_eq!(first_non_finite(&[f64::NEG_INFINITY]), Some(0));
    }
}
