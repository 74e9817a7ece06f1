#!/usr/bin/env bash
# The main job: build target/fmu/cpg.fmu and run the default crawl gait through it.
set -euo pipefail
cd "$(dirname "$0")"
cargo xtask fmu
if [ ! -x .venv/bin/fmpy ]; then python3 -m venv .venv; fi
.venv/bin/pip install -q --disable-pip-version-check -r tests/requirements.txt
mkdir -p results
.venv/bin/fmpy simulate target/fmu/cpg.fmu --output-file results/default_gait.csv
echo "default gait (12 s at 1 ms): results/default_gait.csv"
