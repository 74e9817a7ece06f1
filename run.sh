#!/usr/bin/env bash
# The main job: build target/fmu/cpg.fmu, then optimize its crawl gait on the ERS-7 plant with the paper's
# settings (tournament method, population 50 x 50 generations, 12 s evaluations, seeded with the hand-tuned
# gait) on the tree engine (the optimizer's default; about 1.5 min), re-simulating the best gaits on Rapier
# for summary.md (--engine rapier optimizes on Rapier, about 18 min). Results (summary.md, best.json,
# best.fmu, ...) go to results/<timestamp>/. Extra arguments are passed to the optimizer, e.g.
# ./run.sh --method both --runs 30.
set -euo pipefail
cd "$(dirname "$0")"
scripts/setup
cargo xtask fmu
cargo build --release -p optimizer
exec ./target/release/optimizer --fmu target/fmu/cpg.fmu --seed-gait "$@"
