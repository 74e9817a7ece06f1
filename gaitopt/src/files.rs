//! Reading the files a session is given or left (checkpoint, runs in progress, `best.json`, the workers'
//! settings of `--isolate`, a `--urdf` robot): each bounded in size before it is read, and decoded with
//! errors that name the file and, for JSON, the field (`settings.ga.population`, `parameters.muFL`).
//!
//! JSON has no NaN or infinity: serde_json refuses `NaN`, `Infinity` and numbers out of the range of an
//! `f64` (`1e999`), and a `null` where a number is expected. What a decoded file may still hold that the
//! program cannot use (a negative duration, bounds the wrong way round) is checked by its reader
//! ([`crate::session::Settings::check`], [`crate::session::BestGait::parameter_values`]).

use std::fs::File;
use std::io::Read;
use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::de::DeserializeOwned;

/// 1 MiB.
pub const MIB: u64 = 1 << 20;

/// The largest file of a session folder read (`checkpoint.json`, `runs/METHOD-RUN.json`): 1 GiB, the
/// importer's extraction limit. A run file grows with every chromosome evaluated (about 200 bytes each), so a
/// run of population 1000 x 1000 generations writes about 200 MB; a larger file is not one this optimizer
/// wrote.
pub const SESSION_FILE_LIMIT: u64 = 1024 * MIB;

/// The largest `best.json` read: 1 MiB (the optimizer writes about 1 kB: seven parameters and the metrics).
pub const BEST_JSON_LIMIT: u64 = MIB;

/// The largest `--urdf` robot read: the plant's bound, 16 MiB (models/ers7.urdf is 7 kB; meshes are separate
/// files the plant does not read).
pub const URDF_LIMIT: u64 = plant::model::URDF_LIMIT;

/// The largest workers' settings file of `--isolate` read: a URDF and room for the rest.
pub const EVAL_SETUP_LIMIT: u64 = URDF_LIMIT + MIB;

/// The bytes of `path` (a `what`, e.g. "checkpoint"), refused above `limit` bytes before they are read.
pub fn read_bounded(path: &Path, limit: u64, what: &str) -> Result<Vec<u8>> {
    let file =
        File::open(path).with_context(|| format!("reading the {what} {}", path.display()))?;
    let len = file
        .metadata()
        .with_context(|| format!("reading the {what} {}", path.display()))?
        .len();
    if len > limit {
        bail!(
            "{} is {len} bytes, more than a {what} can be ({limit} bytes): it is not a file this optimizer \
             wrote, or it is damaged",
            path.display()
        );
    }
    let mut bytes = Vec::with_capacity(len as usize);
    // `take` keeps the bound if the file grows while it is read.
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .with_context(|| format!("reading the {what} {}", path.display()))?;
    if bytes.len() as u64 > limit {
        bail!(
            "{} grew past {limit} bytes while it was read: it is not a {what} this optimizer wrote",
            path.display()
        );
    }
    Ok(bytes)
}

/// The text of `path` (a `what`), bounded like [`read_bounded`]; a file that is not UTF-8 is refused with
/// the byte offset where it stops being text.
pub fn read_text(path: &Path, limit: u64, what: &str) -> Result<String> {
    String::from_utf8(read_bounded(path, limit, what)?).map_err(|e| {
        anyhow::anyhow!(
            "{} is not UTF-8 text (at byte {}): it is not a {what}",
            path.display(),
            e.utf8_error().valid_up_to()
        )
    })
}

/// `T` decoded from the JSON file `path` (a `what`), bounded like [`read_bounded`]. An error names the file,
/// the field (as a path from the root, e.g. `settings.ga.population`), the line and column, and what was
/// wrong.
pub fn read_json<T: DeserializeOwned>(path: &Path, limit: u64, what: &str) -> Result<T> {
    let bytes = read_bounded(path, limit, what)?;
    decode_json(&bytes)
        .with_context(|| format!("{} is not a {what} of this optimizer", path.display()))
}

/// `T` decoded from JSON `bytes`, an error naming the field.
pub fn decode_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        if field == "." {
            anyhow::anyhow!("{inner}")
        } else {
            anyhow::anyhow!("field {field}: {inner}")
        }
    })?;
    de.end()
        .map_err(|e| anyhow::anyhow!("text after the JSON value: {e}"))?;
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[allow(dead_code)]
    struct Outer {
        inner: Inner,
    }

    #[derive(Debug, serde::Deserialize)]
    #[allow(dead_code)]
    struct Inner {
        values: Vec<f64>,
    }

    fn error_of(json: &str) -> String {
        format!("{:#}", decode_json::<Outer>(json.as_bytes()).unwrap_err())
    }

    #[test]
    fn errors_name_the_field() {
        let e = error_of(r#"{"inner": {"values": [1, "x"]}}"#);
        assert!(e.contains("field inner.values[1]"), "{e}");
        let e = error_of(r#"{"inner": {"values": [1, null]}}"#);
        assert!(e.contains("field inner.values[1]"), "{e}");
        let e = error_of(r#"{"inner": {}}"#);
        assert!(e.contains("missing field `values`"), "{e}");
    }

    #[test]
    fn no_number_json_cannot_hold_is_read() {
        for bad in ["NaN", "Infinity", "-Infinity", "1e999", "-1e400"] {
            let e = error_of(&format!(r#"{{"inner": {{"values": [{bad}]}}}}"#));
            assert!(e.contains("inner.values"), "{bad}: {e}");
        }
    }

    #[test]
    fn trailing_text_is_refused() {
        let e = format!(
            "{:#}",
            decode_json::<Inner>(br#"{"values": []} {"values": []}"#).unwrap_err()
        );
        assert!(e.contains("text after the JSON value"), "{e}");
    }

    #[test]
    fn files_above_the_limit_are_refused_before_they_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.json");
        std::fs::write(&path, vec![b' '; 2048]).unwrap();
        let e = format!("{:#}", read_bounded(&path, 1024, "checkpoint").unwrap_err());
        assert!(
            e.contains("big.json is 2048 bytes, more than a checkpoint can be (1024 bytes)"),
            "{e}"
        );
        assert_eq!(read_bounded(&path, 2048, "checkpoint").unwrap().len(), 2048);
        std::fs::write(&path, b"ab\xffcd").unwrap();
        let e = format!("{:#}", read_text(&path, 1024, "URDF").unwrap_err());
        assert!(e.contains("is not UTF-8 text (at byte 2)"), "{e}");
    }
}
