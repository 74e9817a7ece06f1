//! Start values from the `modelDescription.xml` the FMU was shipped with.
//!
//! A tool that edits the start values in an FMU's `modelDescription.xml` (as the optimizer does when it writes
//! `best.fmu`) expects the FMU to behave accordingly even when the importer does not set them. So at
//! instantiation the FMI glue applies, with the same range checks as `fmi2SetReal`:
//! 1. the parameter start values of the `modelDescription.xml` next to the `resources` folder named by
//!    `fmuResourceLocation`, when the host extracted it (fmpy's `simulate_fmu`, for one, extracts only
//!    `binaries/` and `resources/`);
//! 2. then `resources/start_values.txt`, lines `name = value` (`#` starts a comment), which travels with the
//!    binary in every tool; `best.fmu` carries one with the same values as its XML.
//!
//! Without either (some hosts pass a location that does not exist) the compiled defaults hold. Generic FMI
//! knowledge: nothing here knows the CPG.

use crate::variables::VarType;
use quick_xml::Reader;
use quick_xml::events::Event;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The largest shipped `modelDescription.xml` read at instantiation: 16 MiB (ours are 20-60 kB; the
/// importer's archive limit is larger, but a model description this size is not one of ours).
pub const MODEL_DESCRIPTION_LIMIT: u64 = 16 << 20;

/// The largest `resources/start_values.txt` read: 1 MiB (one short line per parameter).
pub const START_VALUES_LIMIT: u64 = 1 << 20;

/// The text of the resource file `path` (at most `limit` bytes, UTF-8), or `None` when there is none.
/// A file that exists but cannot be used (not readable, a folder, too large, not UTF-8) is an error naming
/// it: falling back to the compiled values would silently ignore what the FMU was shipped with.
pub fn read_resource(path: &Path, limit: u64) -> Result<Option<String>, String> {
    let file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("cannot read {}: {e}", path.display())),
    };
    let meta = file
        .metadata()
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if !meta.is_file() {
        return Err(format!("{} is not a file", path.display()));
    }
    if meta.len() > limit {
        return Err(format!(
            "{} is {} bytes, more than the {limit} bytes such a file can be",
            path.display(),
            meta.len()
        ));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if bytes.len() as u64 > limit {
        return Err(format!(
            "{} grew past {limit} bytes while it was read",
            path.display()
        ));
    }
    String::from_utf8(bytes).map(Some).map_err(|e| {
        format!(
            "{} is not UTF-8 text (at byte {})",
            path.display(),
            e.utf8_error().valid_up_to()
        )
    })
}

/// The folder of the extracted FMU (the parent of `resources/`) from an `fmuResourceLocation` URI.
pub fn fmu_root_from_resource_uri(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    // file:///path, file://localhost/path and file:/path are all seen in the wild.
    let path = if let Some(r) = rest.strip_prefix("//") {
        let slash = r.find('/')?;
        let host = &r[..slash];
        if !(host.is_empty() || host == "localhost") {
            return None;
        }
        &r[slash..]
    } else {
        rest
    };
    let decoded = percent_decode(path)?;
    let p = PathBuf::from(decoded.trim_end_matches('/'));
    p.parent().map(|q| q.to_path_buf())
}

fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = s.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// `(value reference, start)` of every Real parameter with a start value, in document order.
pub fn real_parameter_starts(xml: &str) -> Result<Vec<(u32, f64)>, String> {
    Ok(parameter_starts(xml)?
        .into_iter()
        .filter(|(_, family, _)| *family == VarType::Real)
        .map(|(vr, _, v)| (vr, v))
        .collect())
}

/// `(value reference, type family, start)` of every Real, Integer and Enumeration parameter with a start
/// value, in document order; the family is [`VarType::Real`] or [`VarType::Integer`] (Enumerations are read and
/// written as Integers). The XML is read after the bounds of [`xml_bounds::check`] (nesting depth, attributes
/// per element: this reader looks up attributes with quick-xml's duplicate check, quadratic in their number).
pub fn parameter_starts(xml: &str) -> Result<Vec<(u32, VarType, f64)>, String> {
    xml_bounds::check(xml).map_err(|e| {
        let (line, column) = e.position();
        format!("modelDescription.xml is refused at line {line}, column {column}: {e}")
    })?;
    let mut reader = Reader::from_str(xml);
    let mut out = vec![];
    // The ScalarVariable being read: (name, value reference, is parameter).
    let mut current: Option<(String, u32, bool)> = None;
    loop {
        let event = reader
            .read_event()
            .map_err(|e| format!("modelDescription.xml is not well-formed: {e}"))?;
        match event {
            Event::Start(e) | Event::Empty(e) => {
                let attr = |key: &[u8]| -> Option<String> {
                    e.attributes()
                        .flatten()
                        .find(|a| a.key.as_ref() == key)
                        .and_then(|a| a.unescape_value().ok().map(|v| v.into_owned()))
                };
                match e.name().as_ref() {
                    b"ScalarVariable" => {
                        let name = attr(b"name").unwrap_or_default();
                        let vr = attr(b"valueReference")
                            .and_then(|v| v.parse().ok())
                            .ok_or_else(|| {
                                format!("ScalarVariable {name} has no valid valueReference")
                            })?;
                        let param = attr(b"causality").as_deref() == Some("parameter");
                        current = Some((name, vr, param));
                    }
                    tag @ (b"Real" | b"Integer" | b"Enumeration") => {
                        if let (Some((name, vr, true)), Some(start)) = (&current, attr(b"start")) {
                            let family = if tag == b"Real" {
                                VarType::Real
                            } else {
                                VarType::Integer
                            };
                            let v: f64 = match family {
                                VarType::Real => start.trim().parse().ok(),
                                _ => start.trim().parse::<i32>().ok().map(f64::from),
                            }
                            .ok_or_else(|| {
                                format!("{name}: start=\"{start}\" is not a number of its type")
                            })?;
                            out.push((*vr, family, v));
                        }
                    }
                    _ => {}
                }
            }
            Event::End(e) if e.name().as_ref() == b"ScalarVariable" => current = None,
            Event::Eof => break,
            _ => {}
        }
    }
    Ok(out)
}

/// `(name, value)` pairs of a `start_values.txt`; a name given twice is refused (which one was meant?).
/// The values are checked against each variable's range (NaN and infinities refused) where they are
/// applied.
pub fn parse_start_values_txt(text: &str) -> Result<Vec<(String, f64)>, String> {
    let mut out: Vec<(String, f64)> = vec![];
    let mut first_line = std::collections::HashMap::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let (name, value) = line
            .split_once('=')
            .ok_or_else(|| format!("line {}: expected `name = value`, got `{line}`", i + 1))?;
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| format!("line {}: `{}` is not a number", i + 1, value.trim()))?;
        let name = name.trim().to_string();
        if let Some(first) = first_line.insert(name.clone(), i + 1) {
            return Err(format!(
                "line {}: {name} is given again (first at line {first}); give each parameter once",
                i + 1
            ));
        }
        out.push((name, v));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resource_uris() {
        assert_eq!(
            fmu_root_from_resource_uri("file:///tmp/a%20b/resources"),
            Some(PathBuf::from("/tmp/a b"))
        );
        assert_eq!(
            fmu_root_from_resource_uri("file:///tmp/x/resources/"),
            Some(PathBuf::from("/tmp/x"))
        );
        assert_eq!(
            fmu_root_from_resource_uri("file://localhost/tmp/x/resources"),
            Some(PathBuf::from("/tmp/x"))
        );
        assert_eq!(
            fmu_root_from_resource_uri("file:/tmp/x/resources"),
            Some(PathBuf::from("/tmp/x"))
        );
        assert_eq!(fmu_root_from_resource_uri("http://x/resources"), None);
        assert_eq!(
            fmu_root_from_resource_uri("file://otherhost/x/resources"),
            None
        );
    }

    #[test]
    fn start_values_txt() {
        let v = parse_start_values_txt("# best gait\nmuFL = 900\n\n omega_sw=8 # fast\n").unwrap();
        assert_eq!(
            v,
            vec![("muFL".to_string(), 900.0), ("omega_sw".to_string(), 8.0)]
        );
        assert!(
            parse_start_values_txt("muFL 900")
                .unwrap_err()
                .contains("line 1")
        );
        assert!(
            parse_start_values_txt("muFL = x")
                .unwrap_err()
                .contains("`x`")
        );
    }

    #[test]
    fn a_parameter_given_twice_is_refused() {
        let e = parse_start_values_txt("muFL = 900\nOFL = 1\nmuFL = 800\n").unwrap_err();
        assert!(
            e.contains("line 3: muFL is given again (first at line 1)"),
            "{e}"
        );
    }

    #[test]
    fn resources_that_exist_but_cannot_be_used_are_errors() {
        let dir = std::env::temp_dir().join(format!("fmi_export-resource-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(read_resource(&dir.join("none.txt"), 10), Ok(None));
        let e = read_resource(&dir, 10).unwrap_err();
        assert!(e.contains("is not a file"), "{e}");
        let big = dir.join("big.txt");
        std::fs::write(&big, "x".repeat(11)).unwrap();
        let e = read_resource(&big, 10).unwrap_err();
        assert!(e.contains("big.txt is 11 bytes, more than the 10"), "{e}");
        std::fs::write(&big, b"ab\xff").unwrap();
        let e = read_resource(&big, 10).unwrap_err();
        assert!(e.contains("not UTF-8 text (at byte 2)"), "{e}");
        std::fs::write(&big, "muFL = 1").unwrap();
        assert_eq!(read_resource(&big, 10), Ok(Some("muFL = 1".into())));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn deep_or_wide_xml_is_refused_with_its_position() {
        let deep = format!(
            "<fmiModelDescription>\n{}{}</fmiModelDescription>",
            "<a>".repeat(300),
            "</a>".repeat(300)
        );
        let e = real_parameter_starts(&deep).unwrap_err();
        assert!(
            e.contains("line 2") && e.contains("more than 256 levels"),
            "{e}"
        );
        let wide: String = (0..1000).map(|i| format!(" a{i}=\"1\"")).collect();
        let e = real_parameter_starts(&format!("<fmiModelDescription{wide}/>")).unwrap_err();
        assert!(e.contains("more than 256 attributes"), "{e}");
    }

    #[test]
    fn bad_start_is_an_error() {
        let xml = r#"<fmiModelDescription><ModelVariables>
            <ScalarVariable name="a" valueReference="3" causality="parameter"><Real start="abc"/></ScalarVariable>
            </ModelVariables></fmiModelDescription>"#;
        assert!(real_parameter_starts(xml).unwrap_err().contains("abc"));
    }
}
