//! Helpers shared by the optimizer's CLI tests.

use std::path::{Path, PathBuf};

/// The CPG FMU built by `cargo xtask fmu` (test.sh builds it first).
pub fn cpg_fmu() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fmu/cpg.fmu");
    assert!(
        p.is_file(),
        "{} is missing: run cargo xtask fmu",
        p.display()
    );
    p
}
