//! Safe extraction of `.fmu` archives, and rewriting of start values in a copy of one.

use std::collections::HashMap;
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Component, Path, PathBuf};

use super::model_description::{ModelDescription, VariableType};
use super::{FmiError, OpenOptions};
use crate::xml_edit::{AttributeEdit, VALUE_ELEMENTS};

/// Default bound on the bytes extracted from one FMU (1 GiB).
pub const DEFAULT_MAX_EXTRACTED_BYTES: u64 = 1 << 30;

/// Upper bound on the number of entries in one archive.
const MAX_ENTRIES: usize = 100_000;

const ZIP_LOCAL_HEADER: &[u8; 4] = b"PK\x03\x04";
const ZIP_EMPTY_ARCHIVE: &[u8; 4] = b"PK\x05\x06";

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> FmiError + '_ {
    move |source| FmiError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Opens `path` as a zip archive, telling "not a zip" from "truncated/corrupt zip".
fn open_zip(path: &Path) -> Result<zip::ZipArchive<File>, FmiError> {
    let mut file = File::open(path).map_err(io_err(path))?;
    let mut magic = [0u8; 4];
    let n = read_up_to(&mut file, &mut magic).map_err(io_err(path))?;
    if n < 4 || (&magic != ZIP_LOCAL_HEADER && &magic != ZIP_EMPTY_ARCHIVE) {
        return Err(FmiError::NotAZip {
            path: path.to_path_buf(),
        });
    }
    let file = File::open(path).map_err(io_err(path))?;
    zip::ZipArchive::new(file).map_err(|e| FmiError::TruncatedZip {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })
}

fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match r.read(&mut buf[filled..])? {
            0 => break,
            n => filled += n,
        }
    }
    Ok(filled)
}

/// Checks an entry name and returns its relative path inside the extraction folder (`None` for the root).
fn safe_relative_path(archive: &Path, name: &str) -> Result<Option<PathBuf>, FmiError> {
    let unsafe_entry = |reason| FmiError::UnsafeEntry {
        archive: archive.to_path_buf(),
        entry: name.to_string(),
        reason,
    };
    if name.contains('\0') {
        return Err(unsafe_entry("the name contains a NUL byte"));
    }
    let normalized = name.replace('\\', "/");
    if normalized.starts_with('/') {
        return Err(unsafe_entry("absolute paths are not allowed"));
    }
    let bytes = normalized.as_bytes();
    if bytes.len() >= 2 && bytes[1] == b':' && bytes[0].is_ascii_alphabetic() {
        return Err(unsafe_entry("drive-letter paths are not allowed"));
    }
    let mut rel = PathBuf::new();
    for comp in Path::new(&normalized).components() {
        match comp {
            Component::Normal(part) => rel.push(part),
            Component::CurDir => {}
            Component::ParentDir => {
                return Err(unsafe_entry("'..' would leave the extraction folder"));
            }
            Component::RootDir | Component::Prefix(_) => {
                return Err(unsafe_entry("absolute paths are not allowed"));
            }
        }
    }
    Ok((!rel.as_os_str().is_empty()).then_some(rel))
}

/// Extracts the archive into a new private folder under `options.temp_root`.
///
/// Every entry is checked before anything is written: names with `..`, absolute names and symbolic links
/// are rejected, and the total size is bounded (both the declared sizes and the bytes actually inflated).
/// On any error the partially filled folder is removed.
pub(crate) fn extract(path: &Path, options: &OpenOptions) -> Result<tempfile::TempDir, FmiError> {
    let mut zip = open_zip(path)?;
    let truncated = |e: zip::result::ZipError| FmiError::TruncatedZip {
        path: path.to_path_buf(),
        detail: e.to_string(),
    };
    if zip.len() > MAX_ENTRIES {
        return Err(FmiError::TooManyEntries {
            archive: path.to_path_buf(),
            count: zip.len(),
            limit: MAX_ENTRIES,
        });
    }
    let limit = options.max_extracted_bytes;
    // Pass 1: vet every entry before creating anything.
    let mut plan = Vec::with_capacity(zip.len());
    let mut declared: u64 = 0;
    for i in 0..zip.len() {
        let entry = zip.by_index_raw(i).map_err(truncated)?;
        let name = entry.name().to_string();
        let rel = safe_relative_path(path, &name)?;
        let mode = entry.unix_mode().unwrap_or(0);
        if mode & 0o170000 == 0o120000 {
            return Err(FmiError::UnsafeEntry {
                archive: path.to_path_buf(),
                entry: name,
                reason: "symbolic links are not allowed",
            });
        }
        declared = declared.saturating_add(entry.size());
        if declared > limit {
            return Err(FmiError::TooLarge {
                archive: path.to_path_buf(),
                limit,
            });
        }
        plan.push((rel, entry.is_dir() || name.ends_with('/')));
    }
    let dir = match &options.temp_root {
        Some(root) => tempfile::Builder::new()
            .prefix("gaitfmu-fmu-")
            .tempdir_in(root)
            .map_err(io_err(root))?,
        None => tempfile::Builder::new()
            .prefix("gaitfmu-fmu-")
            .tempdir()
            .map_err(io_err(&std::env::temp_dir()))?,
    };
    // Pass 2: write. No entry is a link and no name leaves `dir`, so nothing can be written outside it.
    let mut written: u64 = 0;
    for (i, (rel, is_dir)) in plan.into_iter().enumerate() {
        let Some(rel) = rel else { continue };
        let target = dir.path().join(&rel);
        if is_dir {
            std::fs::create_dir_all(&target).map_err(io_err(&target))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(io_err(parent))?;
        }
        let mut entry = zip.by_index(i).map_err(truncated)?;
        let mut out = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&target)
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::AlreadyExists {
                    FmiError::UnsafeEntry {
                        archive: path.to_path_buf(),
                        entry: entry.name().to_string(),
                        reason: "the archive holds this path twice",
                    }
                } else {
                    io_err(&target)(e)
                }
            })?;
        let remaining = limit - written;
        let copied =
            std::io::copy(&mut (&mut entry).take(remaining + 1), &mut out).map_err(|e| {
                FmiError::TruncatedZip {
                    path: path.to_path_buf(),
                    detail: format!("while inflating '{}': {e}", rel.display()),
                }
            })?;
        written += copied;
        if written > limit {
            return Err(FmiError::TooLarge {
                archive: path.to_path_buf(),
                limit,
            });
        }
    }
    Ok(dir)
}

/// Writes a copy of the FMU archive `src` to `dst` in which the `start` attribute of each named
/// ScalarVariable is replaced. All other entries are copied byte for byte (same compression); in
/// `modelDescription.xml` only the `start` attributes change.
///
/// Each name must exist, be Real, Integer or Enumeration (integer values for the latter two), already have
/// a start value, and the value must be finite and within the variable's `min`/`max`.
pub fn write_with_start_values(
    src: &Path,
    dst: &Path,
    starts: &[(&str, f64)],
) -> Result<(), FmiError> {
    let mut zip = open_zip(src)?;
    let truncated = |e: zip::result::ZipError| FmiError::TruncatedZip {
        path: src.to_path_buf(),
        detail: e.to_string(),
    };
    let xml = {
        let mut entry =
            zip.by_name("modelDescription.xml")
                .map_err(|_| FmiError::MissingModelDescription {
                    archive: src.to_path_buf(),
                })?;
        let mut xml = String::new();
        // Bounded as opening bounds the whole archive: a deflated entry can claim any size.
        (&mut entry)
            .take(DEFAULT_MAX_EXTRACTED_BYTES + 1)
            .read_to_string(&mut xml)
            .map_err(|e| FmiError::TruncatedZip {
                path: src.to_path_buf(),
                detail: format!("while reading modelDescription.xml: {e}"),
            })?;
        if xml.len() as u64 > DEFAULT_MAX_EXTRACTED_BYTES {
            return Err(FmiError::TooLarge {
                archive: src.to_path_buf(),
                limit: DEFAULT_MAX_EXTRACTED_BYTES,
            });
        }
        xml
    };
    let md = ModelDescription::parse(&xml)?;
    let mut replacements: HashMap<&str, String> = HashMap::new();
    for &(name, value) in starts {
        let var = md.require_variable(name)?;
        let bad = |reason: &str| FmiError::BadStartValue {
            name: name.to_string(),
            value,
            reason: reason.to_string(),
        };
        if !value.is_finite() {
            return Err(bad("start values must be finite"));
        }
        if var.start.is_none() {
            return Err(bad(
                "the variable has no start attribute (a calculated variable cannot be given one)",
            ));
        }
        if var.min.is_some_and(|m| value < m) || var.max.is_some_and(|m| value > m) {
            return Err(bad(&format!(
                "outside the declared range [{}, {}]",
                var.min.unwrap_or(f64::NEG_INFINITY),
                var.max.unwrap_or(f64::INFINITY)
            )));
        }
        let text = match var.var_type {
            VariableType::Real => format_real(value),
            VariableType::Integer | VariableType::Enumeration => {
                if value.fract() != 0.0 || value.abs() > i32::MAX as f64 {
                    return Err(bad("the variable is an Integer; give a whole 32-bit value"));
                }
                format!("{}", value as i32)
            }
            other => {
                return Err(FmiError::WrongType {
                    name: name.to_string(),
                    expected: "Real",
                    found: other.as_str(),
                });
            }
        };
        replacements.insert(name, text);
    }
    let new_xml = replace_starts(&xml, &replacements)?;

    let dst_dir = match dst.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = tempfile::NamedTempFile::new_in(&dst_dir).map_err(io_err(&dst_dir))?;
    let mut writer = zip::ZipWriter::new(tmp);
    for i in 0..zip.len() {
        let entry = zip.by_index_raw(i).map_err(truncated)?;
        if entry.name() == "modelDescription.xml" {
            let options = zip::write::SimpleFileOptions::default()
                .compression_method(zip::CompressionMethod::Deflated);
            writer
                .start_file("modelDescription.xml", options)
                .map_err(truncated)?;
            writer.write_all(new_xml.as_bytes()).map_err(io_err(dst))?;
        } else {
            writer.raw_copy_file(entry).map_err(truncated)?;
        }
    }
    let tmp = writer.finish().map_err(|e| FmiError::Io {
        path: dst.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    tmp.persist(dst).map_err(|e| FmiError::Io {
        path: dst.to_path_buf(),
        source: e.error,
    })?;
    Ok(())
}

/// Shortest text that parses back to exactly `v`.
fn format_real(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-5..1e16).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Re-emits the XML event by event, changing only `start` on the type element of the named variables.
fn replace_starts(xml: &str, replacements: &HashMap<&str, String>) -> Result<String, FmiError> {
    crate::xml_edit::edit_attribute(
        xml,
        &AttributeEdit {
            owner: b"ScalarVariable",
            children: VALUE_ELEMENTS,
            attribute: "start",
            new_value: &|name| replacements.get(name).map(String::as_str),
        },
    )
    .map_err(|e| {
        let (line, column) = e.line_column(xml);
        FmiError::MalformedXml {
            line,
            column,
            message: e.message,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entry_names_are_vetted() {
        let a = Path::new("x.fmu");
        assert!(
            safe_relative_path(a, "binaries/linux64/m.so")
                .unwrap()
                .is_some()
        );
        assert!(
            safe_relative_path(a, "./modelDescription.xml")
                .unwrap()
                .is_some()
        );
        assert!(safe_relative_path(a, "resources/").unwrap().is_some());
        for bad in [
            "../../evil",
            "a/../../b",
            "/etc/passwd",
            "..\\evil",
            "C:/x",
            "\\abs",
        ] {
            assert!(
                matches!(
                    safe_relative_path(a, bad),
                    Err(FmiError::UnsafeEntry { .. })
                ),
                "{bad} accepted"
            );
        }
    }

    #[test]
    fn format_real_round_trips() {
        for v in [
            0.0,
            1.0,
            -10.5,
            0.1,
            1e-300,
            6.02214076e23,
            900.0,
            1.0 / 3.0,
        ] {
            assert_eq!(format_real(v).parse::<f64>().unwrap(), v);
        }
    }

    #[test]
    fn replace_starts_changes_only_starts() {
        let xml = r#"<a><ScalarVariable name="x" valueReference="0"><Real start="1" min="0"/></ScalarVariable><ScalarVariable name="y" valueReference="1"><Real start="2"/></ScalarVariable></a>"#;
        let mut r = HashMap::new();
        r.insert("x", "5".to_string());
        let out = replace_starts(xml, &r).unwrap();
        assert_eq!(out, xml.replace("start=\"1\"", "start=\"5\""));
    }
}
