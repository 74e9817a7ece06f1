//! The one builder of the test FMUs written in C: a `modelDescription.xml`, a C source compiled with gcc
//! into `binaries/linux64/<modelIdentifier>.so`, and any further entries, zipped into `<modelIdentifier>.fmu`.
//! The models ([`crate::CFmuOptions`], [`crate::bad_fmu`]) only write their XML and their C.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// What goes into a test FMU built from C. Leaving out the model description or the binary makes a
/// broken archive on purpose.
#[derive(Debug, Clone)]
pub struct CFmuParts {
    /// The `modelIdentifier`: it names the C file, the shared library and the archive.
    pub model_identifier: String,
    /// The `modelDescription.xml` text; `None` leaves it out of the archive.
    pub model_description: Option<String>,
    /// The C source of the binary; `None` leaves the binary out of the archive (and runs no gcc).
    pub c_source: Option<String>,
    /// Further `(name in the archive, content)` entries, after the model description and the binary.
    pub extra_entries: Vec<(String, Vec<u8>)>,
}

impl CFmuParts {
    /// The archive's entries in order (model description, binary, the extra entries), compiling the
    /// binary in `dir`; tests that add hostile entries zip these with [`write_zip`] themselves.
    pub fn entries(&self, dir: &Path) -> Vec<(String, Vec<u8>)> {
        let mut entries = Vec::new();
        if let Some(xml) = &self.model_description {
            entries.push(("modelDescription.xml".to_string(), xml.clone().into_bytes()));
        }
        if let Some(source) = &self.c_source {
            let so = compile_shared_library(dir, &self.model_identifier, source);
            entries.push((
                format!("binaries/linux64/{}.so", self.model_identifier),
                std::fs::read(so).unwrap(),
            ));
        }
        entries.extend(self.extra_entries.iter().cloned());
        entries
    }

    /// Builds `dir/<modelIdentifier>.fmu` (creating `dir`) and returns its path.
    pub fn build(&self, dir: &Path) -> PathBuf {
        std::fs::create_dir_all(dir).unwrap();
        let entries = self.entries(dir);
        let path = dir.join(format!("{}.fmu", self.model_identifier));
        write_zip(&path, &entries);
        path
    }
}

/// Writes `source` to `dir/<name>.c` and compiles it with gcc into the shared library `dir/<name>.so`
/// (`-O2 -Wall`, only the symbols marked visible exported); returns the library's path.
pub fn compile_shared_library(dir: &Path, name: &str, source: &str) -> PathBuf {
    let src = dir.join(format!("{name}.c"));
    std::fs::write(&src, source).unwrap();
    let so = dir.join(format!("{name}.so"));
    let out = Command::new("gcc")
        .args([
            "-shared",
            "-fPIC",
            "-O2",
            "-Wall",
            "-fvisibility=hidden",
            "-o",
        ])
        .arg(&so)
        .arg(&src)
        .arg("-lm")
        .output()
        .expect("gcc must be installed to build the test FMU (scripts/setup installs it)");
    assert!(
        out.status.success(),
        "gcc failed on {}:\n{}",
        src.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    so
}

/// The (name, content) entries of the zip at `path`, in the archive's order (to rewrite one with
/// [`write_zip`]).
pub fn read_zip(path: &Path) -> Vec<(String, Vec<u8>)> {
    let mut zip = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
    (0..zip.len())
        .map(|i| {
            let mut entry = zip.by_index(i).unwrap();
            let mut data = vec![];
            std::io::Read::read_to_end(&mut entry, &mut data).unwrap();
            (entry.name().to_string(), data)
        })
        .collect()
}

/// Writes a zip with the given (name, content) entries, deflated.
pub fn write_zip(path: &Path, entries: &[(String, Vec<u8>)]) {
    let file = std::fs::File::create(path).unwrap();
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for (name, data) in entries {
        zip.start_file(name.as_str(), options).unwrap();
        zip.write_all(data).unwrap();
    }
    zip.finish().unwrap();
}
