#!/usr/bin/env bash
# The whole test suite: formatting, lints, Rust unit and integration tests, then the fmpy/pytest suite on the
# packaged FMU. Needs cargo, python3 and libclang-dev (for fmi-sys); creates .venv on first use.
set -euo pipefail
cd "$(dirname "$0")"
cargo fmt --all -- --check
cargo xtask fmu
if [ ! -x .venv/bin/pytest ]; then python3 -m venv .venv; fi
.venv/bin/pip install -q --disable-pip-version-check -r tests/requirements.txt
cargo clippy --workspace --all-targets -- -D warnings
# --include-ignored: the fmpy cross-checks in sim's tests need the venv's python on PATH.
PATH="$PWD/.venv/bin:$PATH" cargo test --workspace -- --include-ignored
.venv/bin/pytest -q tests
