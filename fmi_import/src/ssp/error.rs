//! The one error type of the SSP system master.

use std::path::PathBuf;

use crate::FmiError;

/// Everything that can go wrong while reading or running an SSP system. Each message names the file,
/// component, connector or connection concerned and what to do.
#[derive(Debug, thiserror::Error)]
pub enum SspError {
    /// The `.ssp` archive could not be extracted (not a zip, unsafe entry, too large, ...).
    #[error("cannot unpack the SSP {archive}: {error}")]
    Archive {
        /// The `.ssp` file.
        archive: PathBuf,
        /// What the archive checks reported (in the message, not as a separate source).
        error: FmiError,
    },
    /// The archive has no `SystemStructure.ssd` at its root.
    #[error(
        "{archive} has no SystemStructure.ssd at its root: not an SSP archive, or packed one folder too deep"
    )]
    MissingSsd {
        /// The `.ssp` file.
        archive: PathBuf,
    },
    /// A file could not be read.
    #[error("I/O error on {path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error (in the message).
        error: std::io::Error,
    },
    /// An SSD or SSV file is not well-formed XML.
    #[error("malformed XML in {file} at line {line}, column {column}: {message}")]
    MalformedXml {
        /// The file inside the SSP.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser reported.
        message: String,
    },
    /// An SSD or SSV file goes past a bound of the XML reader (nesting depth, attributes per element; see
    /// the `xml_bounds` crate): refused before it is parsed.
    #[error("{file} refused at line {line}, column {column}: {problem}")]
    XmlBound {
        /// The file inside the SSP.
        file: String,
        /// 1-based line of the element concerned.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Which bound, and why it is there.
        problem: String,
    },
    /// An SSD or SSV file is well-formed but not what SSP 1.0 (or this master) accepts.
    #[error("invalid {file} (line {line}): {message}")]
    Invalid {
        /// The file inside the SSP.
        file: String,
        /// 1-based line of the element.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The SSD is not SSP 1.x.
    #[error("unsupported SSD version \"{found}\": this master reads SSP 1.0")]
    UnsupportedVersion {
        /// The version found.
        found: String,
    },
    /// A component's or parameter binding's source is not a file inside the archive.
    #[error("component '{component}': source \"{source_uri}\" {problem}")]
    BadSource {
        /// The component (or "parameter binding").
        component: String,
        /// The URI given.
        source_uri: String,
        /// What is wrong.
        problem: &'static str,
    },
    /// A referenced file is not in the archive.
    #[error(
        "component '{component}': \"{source_uri}\" is not in the SSP archive (put the file under resources/ or fix the source attribute)"
    )]
    MissingResource {
        /// The component (or "parameter binding").
        component: String,
        /// The URI given.
        source_uri: String,
    },
    /// A component is not an FMU.
    #[error(
        "component '{component}' has type \"{component_type}\": only FMUs (application/x-fmu-sharedlibrary) can be simulated"
    )]
    UnsupportedComponent {
        /// The component.
        component: String,
        /// Its MIME type.
        component_type: String,
    },
    /// Loading or calling a component's FMU failed.
    #[error("component '{component}': {error}")]
    Fmi {
        /// The component.
        component: String,
        /// The importer's error (in the message).
        error: FmiError,
    },
    /// Two components have the same name.
    #[error("two components are named '{0}': component names must be unique in a system")]
    DuplicateComponent(String),
    /// A connection is unusable; `problem` says why.
    #[error("connection {connection}: {problem}")]
    Connection {
        /// The connection, as `a.y -> b.u`.
        connection: String,
        /// What is wrong and what to do.
        problem: String,
    },
    /// The connections form an algebraic loop (a cycle through outputs that depend directly on inputs).
    #[error(
        "algebraic loop through the connections {}: each of these outputs depends directly on an input of the cycle (ModelStructure), so no exchange order exists; break the loop (e.g. an FMU output that does not feed through)",
        .connections.join(", ")
    )]
    AlgebraicLoop {
        /// The connections in the cycle.
        connections: Vec<String>,
    },
    /// A parameter value cannot be applied.
    #[error("parameter {name}: {problem}")]
    Parameter {
        /// `component.variable`.
        name: String,
        /// What is wrong.
        problem: String,
    },
    /// A `component.variable` name does not resolve.
    #[error("'{name}': {problem}")]
    UnknownName {
        /// The name asked for.
        name: String,
        /// What is wrong, with the valid choices.
        problem: String,
    },
    /// The run settings are unusable.
    #[error("invalid SSP run settings: {0}")]
    Config(String),
    /// A Real value handed over a connection is NaN or infinite.
    #[error(
        "connection {connection} carries {value} at t = {time} s: the producing FMU diverged (check its parameters)"
    )]
    NonFinite {
        /// The connection.
        connection: String,
        /// The value.
        value: f64,
        /// The communication point.
        time: f64,
    },
}
