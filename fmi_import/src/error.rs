//! The one error type of the importer.

use std::fmt;
use std::path::PathBuf;

/// An `fmi2Status` value other than `fmi2OK`, as returned by an FMU function.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiStatus {
    /// `fmi2Warning`: the call succeeded but the FMU reports a problem (logged, not an error).
    Warning,
    /// `fmi2Discard`: the call did not complete (e.g. a step was rejected).
    Discard,
    /// `fmi2Error`: the call failed; the instance may be reset or freed.
    Error,
    /// `fmi2Fatal`: the FMU's computations are irreparably corrupted.
    Fatal,
    /// `fmi2Pending`: an asynchronous step is still running.
    Pending,
    /// A value outside the FMI 2.0 enumeration.
    Unknown(u32),
}

impl FmiStatus {
    /// Maps a raw `fmi2Status` (0 = OK gives `None`).
    pub fn from_raw(raw: u32) -> Option<FmiStatus> {
        match raw {
            0 => None,
            1 => Some(FmiStatus::Warning),
            2 => Some(FmiStatus::Discard),
            3 => Some(FmiStatus::Error),
            4 => Some(FmiStatus::Fatal),
            5 => Some(FmiStatus::Pending),
            other => Some(FmiStatus::Unknown(other)),
        }
    }
}

impl fmt::Display for FmiStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FmiStatus::Warning => f.write_str("fmi2Warning"),
            FmiStatus::Discard => f.write_str("fmi2Discard"),
            FmiStatus::Error => f.write_str("fmi2Error"),
            FmiStatus::Fatal => f.write_str("fmi2Fatal"),
            FmiStatus::Pending => f.write_str("fmi2Pending"),
            FmiStatus::Unknown(v) => write!(f, "unknown fmi2Status {v}"),
        }
    }
}

fn join_messages(messages: &[String]) -> String {
    if messages.is_empty() {
        "the FMU logged nothing".to_string()
    } else {
        format!("the FMU logged: {}", messages.join(" | "))
    }
}

fn join_names(names: &[String]) -> String {
    if names.is_empty() {
        "no similar names".to_string()
    } else {
        format!("did you mean {}?", names.join(", "))
    }
}

/// Everything that can go wrong while loading or running an FMU. Each message names the file, entry,
/// symbol or variable concerned and what to do.
#[derive(Debug, thiserror::Error)]
pub enum FmiError {
    /// A file could not be read or written.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file does not start with a zip signature.
    #[error("{path} is not a zip archive (an .fmu must be a zip file): check the path")]
    NotAZip {
        /// The file given as FMU.
        path: PathBuf,
    },
    /// The file starts like a zip but its directory or an entry cannot be read.
    #[error(
        "{path} is a truncated or corrupt zip archive ({detail}): re-export or re-download the FMU"
    )]
    TruncatedZip {
        /// The archive.
        path: PathBuf,
        /// What the zip reader reported.
        detail: String,
    },
    /// An entry would be written outside the extraction folder, or is a link.
    #[error("unsafe entry '{entry}' in {archive}: {reason}; refusing to extract this FMU")]
    UnsafeEntry {
        /// The archive.
        archive: PathBuf,
        /// The entry's name as stored in the zip.
        entry: String,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// The archive would extract to more bytes than allowed.
    #[error(
        "{archive} extracts to more than {limit} bytes (zip bomb?): raise OpenOptions::max_extracted_bytes if it is genuine"
    )]
    TooLarge {
        /// The archive.
        archive: PathBuf,
        /// The bound in bytes.
        limit: u64,
    },
    /// The archive has more entries than allowed.
    #[error("{archive} has {count} entries, more than the {limit} allowed: not a plausible FMU")]
    TooManyEntries {
        /// The archive.
        archive: PathBuf,
        /// Number of entries.
        count: usize,
        /// The bound.
        limit: usize,
    },
    /// `modelDescription.xml` is not at the root of the archive.
    #[error(
        "{archive} has no modelDescription.xml at its root: not an FMU, or packed one folder too deep"
    )]
    MissingModelDescription {
        /// The archive.
        archive: PathBuf,
    },
    /// The model description is not well-formed XML.
    #[error("malformed modelDescription.xml at line {line}, column {column}: {message}")]
    MalformedXml {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser reported.
        message: String,
    },
    /// The model description goes past a bound of the XML reader (nesting depth, attributes per element;
    /// see the `xml_bounds` crate): refused before it is parsed.
    #[error("modelDescription.xml refused at line {line}, column {column}: {problem}")]
    XmlBound {
        /// 1-based line of the element concerned.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Which bound, and why it is there.
        problem: String,
    },
    /// The XML is well-formed but violates the FMI 2.0 schema (missing or invalid attribute...).
    #[error("invalid modelDescription.xml: {0}")]
    InvalidModelDescription(String),
    /// `fmiVersion` is not 2.0.
    #[error(
        "unsupported fmiVersion \"{found}\": this importer needs FMI 2.0; export the model as FMI 2.0"
    )]
    UnsupportedVersion {
        /// The value found.
        found: String,
    },
    /// The FMU has no CoSimulation element.
    #[error(
        "{archive} has no <CoSimulation> element{}: export the model as an FMI 2.0 Co-Simulation FMU",
        if *.model_exchange { " (it is Model Exchange only)" } else { "" }
    )]
    NoCoSimulation {
        /// The archive.
        archive: PathBuf,
        /// Whether it offers Model Exchange instead.
        model_exchange: bool,
    },
    /// The binary for this platform is missing.
    #[error(
        "{archive} has no binary for this platform: expected {expected} (the FMU must be built for linux64)"
    )]
    MissingBinary {
        /// The archive.
        archive: PathBuf,
        /// The expected path inside the archive.
        expected: String,
    },
    /// `dlopen` failed.
    #[error(
        "cannot load {path}: {message} (wrong architecture or missing dependency? try `ldd` on it)"
    )]
    LoadLibrary {
        /// The shared library.
        path: PathBuf,
        /// What the loader reported.
        message: String,
    },
    /// A required fmi2 function is not exported.
    #[error(
        "{path} does not export {symbol}: every FMI 2.0 Co-Simulation function must be exported"
    )]
    MissingSymbol {
        /// The shared library.
        path: PathBuf,
        /// The missing function.
        symbol: &'static str,
    },
    /// `fmi2GetVersion` of the binary is not 2.x.
    #[error(
        "{path} reports fmi2GetVersion() = \"{found}\", expected \"2.0\": binary and modelDescription disagree"
    )]
    BinaryVersion {
        /// The shared library.
        path: PathBuf,
        /// The version string returned.
        found: String,
    },
    /// `fmi2Instantiate` returned NULL.
    #[error(
        "fmi2Instantiate returned NULL for instance '{instance_name}' (wrong GUID? the binary may not match modelDescription.xml): {}",
        join_messages(.messages)
    )]
    InstantiateFailed {
        /// The instance name passed.
        instance_name: String,
        /// What the FMU logged meanwhile.
        messages: Vec<String>,
    },
    /// No variable with this name.
    #[error("no variable named '{name}' in this FMU: {}", join_names(.close))]
    UnknownVariable {
        /// The name asked for.
        name: String,
        /// Similar names that do exist.
        close: Vec<String>,
    },
    /// The variable is of another type than the accessor used.
    #[error("variable '{name}' is of type {found}, not {expected}: use the {found} accessor")]
    WrongType {
        /// The variable.
        name: String,
        /// The type the accessor handles.
        expected: &'static str,
        /// The declared type.
        found: &'static str,
    },
    /// The variable may not be set (e.g. a calculated output).
    #[error(
        "variable '{name}' has causality {causality} and cannot be set: only parameters, inputs and variables with an exact/approx start can be"
    )]
    NotSettable {
        /// The variable.
        name: String,
        /// Its causality.
        causality: &'static str,
    },
    /// Value-reference and value slices differ in length.
    #[error("{function}: {vrs} value references but {values} values: pass slices of equal length")]
    LengthMismatch {
        /// The function called.
        function: &'static str,
        /// Number of value references.
        vrs: usize,
        /// Number of values.
        values: usize,
    },
    /// A string passed to the FMU contains a NUL byte.
    #[error("{what} contains a NUL byte, which C strings cannot carry: remove it")]
    NulInString {
        /// What the string was for.
        what: String,
    },
    /// An FMU function returned discard, error or fatal.
    #[error("{function} returned {status}: {}", join_messages(.messages))]
    Status {
        /// The fmi2 function.
        function: &'static str,
        /// The status returned.
        status: FmiStatus,
        /// The messages the FMU logged during the call (or the last ones before it).
        messages: Vec<String>,
    },
    /// An earlier call returned fmi2Fatal, so no further calls are allowed on this instance.
    #[error(
        "instance '{instance_name}' returned fmi2Fatal earlier; it can only be dropped: open the FMU again"
    )]
    InstanceDead {
        /// The instance.
        instance_name: String,
    },
    /// A capability the call needs is not declared in modelDescription.xml.
    #[error(
        "this FMU does not declare {capability}=\"true\" in <CoSimulation>; the call is not available"
    )]
    Unsupported {
        /// The capability attribute.
        capability: &'static str,
    },
    /// An FMU state was passed to an instance other than the one that made it.
    #[error(
        "this FMU state belongs to another instance; use it only with the instance it came from"
    )]
    ForeignState,
    /// A value read from the FMU is NaN or infinite (for masters to report; the importer itself passes
    /// values through).
    #[error(
        "output '{name}' of the FMU is {value} (not finite) at t = {time} s: the model diverged"
    )]
    NonFinite {
        /// The variable.
        name: String,
        /// The value read.
        value: f64,
        /// Simulation time of the read.
        time: f64,
    },
    /// The unit of a variable is used but not defined in UnitDefinitions, or has no BaseUnit.
    #[error(
        "unit '{unit}' of variable '{name}' {problem}: add it to <UnitDefinitions> with a <BaseUnit>"
    )]
    UnitNotConvertible {
        /// The variable.
        name: String,
        /// Its unit.
        unit: String,
        /// What is wrong.
        problem: &'static str,
    },
    /// A start value cannot be written (unknown variable kind, out of range, not finite...).
    #[error("cannot set start value of '{name}' to {value}: {reason}")]
    BadStartValue {
        /// The variable.
        name: String,
        /// The value asked for.
        value: f64,
        /// Why not.
        reason: String,
    },
}
