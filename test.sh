#!/usr/bin/env bash
# The whole test suite: formatting, lints, Rust unit and integration tests, then the fmpy/pytest suite on the
# packaged FMU. Needs cargo and python3; scripts/setup installs the rest (system packages, .venv).
set -euo pipefail
cd "$(dirname "$0")"
scripts/setup
cargo fmt --all -- --check
cargo xtask fmu
cargo clippy --workspace --all-targets -- -D warnings
cargo clippy -p optimizer --features mpi --all-targets -- -D warnings
# --include-ignored: the fmpy cross-checks in sim's tests need the venv's python on PATH.
PATH="$PWD/.venv/bin:$PATH" cargo test --workspace -- --include-ignored
# The optimizer on MPI (feature `mpi`): its protocol's unit tests and the mpirun sessions of cli_mpi.rs.
cargo test -p optimizer --features mpi --lib --test cli_mpi
.venv/bin/pytest -q tests
