//! Helpers shared by the optimizer's CLI tests.

use std::path::{Path, PathBuf};

/// A file `cargo xtask fmu` writes to target/fmu (test.sh builds them first).
fn built(name: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../target/fmu")
        .join(name);
    assert!(
        p.is_file(),
        "{} is missing: run cargo xtask fmu",
        p.display()
    );
    p
}

/// The CPG FMU.
pub fn cpg_fmu() -> PathBuf {
    built("cpg.fmu")
}

/// The crawl system (cpg.fmu wired to ers7.fmu).
#[allow(dead_code)] // Not every test crate that shares this module uses it.
pub fn crawl_ssp() -> PathBuf {
    built("crawl.ssp")
}
