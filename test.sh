#!/usr/bin/env bash
# The whole test suite: formatting, lints, Rust unit and integration tests, then the fmpy/pytest suite on the
# packaged FMU. Needs cargo and python3; scripts/setup installs the rest (system packages, .venv).
set -euo pipefail
cd "$(dirname "$0")"
scripts/setup
cargo fmt --all -- --check
cargo xtask fmu
cargo clippy --workspace --all-targets -- -D warnings
# --include-ignored: the fmpy cross-checks in sim's tests need the venv's python on PATH.
PATH="$PWD/.venv/bin:$PATH" cargo test --workspace -- --include-ignored
.venv/bin/pytest -q tests
# The replay page and the figure in headless Chromium (tests/browser; the page is made by the debug binary).
cargo build -q -p optimizer
OPTIMIZER="$PWD/target/debug/optimizer" FMU="$PWD/target/fmu/cpg.fmu" node --test tests/browser/
