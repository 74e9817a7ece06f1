#!/usr/bin/env python3
"""Our NSGA-II (evo::nsga2) against pymoo's NSGA2 with the same population, operators and generations.

Both run pymoo's NSGA-II defaults: population 100, random initial population, binary tournament by
constrained domination and crowding distance, SBX (probability 0.9, each variable 0.5, eta 15), polynomial
mutation (eta 20, probability 1/n per variable), duplicate elimination, rank-and-crowding survival. The table
gives the final front's hypervolume against the reference point 1.1 in every objective (pymoo's
`pymoo.indicators.hv.HV`, ours `evo::nsga2::hypervolume`), median over the seeds, and our median over pymoo's.
The problems are pymoo's ZDT1, ZDT2, ZDT3 (30 variables) and DTLZ2 (10 variables, 3 objectives).

    .venv/bin/python evo/benchmarks/compare_pymoo.py                 # the full table: 30 seeds, writes pymoo.md
    .venv/bin/python evo/benchmarks/compare_pymoo.py --seeds 3 --problems zdt1,dtlz2

The test suite runs a short form (tests/test_evo_crosscheck.py).
"""

import argparse
import json
import os
import sys
import time

import numpy as np
import pymoo
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.indicators.hv import HV
from pymoo.optimize import minimize
from pymoo.problems import get_problem

from benchmark_io import HERE, build_benchmark, run_benchmark, write_report

REFERENCE = 1.1
POPULATION = 100
GENERATIONS = 100
PROBLEMS = ("zdt1", "zdt2", "zdt3", "dtlz2")


def ours(problem, seeds, population=POPULATION, generations=GENERATIONS):
    """Final hypervolumes of our NSGA-II for seeds 0..seeds-1."""
    rows = run_benchmark(["nsga2", problem, str(population), str(generations), f"0..{seeds}"])
    return [row["hypervolume"] for row in rows]


def pymoo_side(problem, seeds, population=POPULATION, generations=GENERATIONS):
    """Final hypervolumes of pymoo's NSGA2 for seeds 1..seeds."""
    p = get_problem(problem)
    indicator = HV(ref_point=np.full(p.n_obj, REFERENCE))
    values = []
    for seed in range(1, seeds + 1):
        res = minimize(p, NSGA2(pop_size=population), ("n_gen", generations), seed=seed, verbose=False)
        values.append(float(indicator(res.F)))
    return values


def compare(problem, seeds):
    start = time.time()
    mine = ours(problem, seeds)
    ours_time = time.time() - start
    start = time.time()
    theirs = pymoo_side(problem, seeds)
    pymoo_time = time.time() - start
    return {
        "problem": problem, "seeds": seeds,
        "ours_median": float(np.median(mine)), "pymoo_median": float(np.median(theirs)),
        "ratio": float(np.median(mine) / np.median(theirs)),
        "ours_iqr": [float(q) for q in np.percentile(mine, [25, 75])],
        "pymoo_iqr": [float(q) for q in np.percentile(theirs, [25, 75])],
        "ours_seconds": ours_time, "pymoo_seconds": pymoo_time,
        "ours": mine, "pymoo": theirs,
    }


def table(rows):
    lines = [
        "| problem | ours: median HV (IQR) | pymoo: median HV (IQR) | ours / pymoo |",
        "| --- | ---: | ---: | ---: |",
    ]
    for r in rows:
        lines.append(
            f"| {r['problem']} | {r['ours_median']:.4f} ({r['ours_iqr'][0]:.4f}-{r['ours_iqr'][1]:.4f}) "
            f"| {r['pymoo_median']:.4f} ({r['pymoo_iqr'][0]:.4f}-{r['pymoo_iqr'][1]:.4f}) | {r['ratio']:.4f} |"
        )
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--problems", default=",".join(PROBLEMS))
    parser.add_argument("--out", default=os.path.join(HERE, "pymoo.md"))
    args = parser.parse_args()
    build_benchmark()
    rows = []
    for problem in args.problems.split(","):
        row = compare(problem, args.seeds)
        print(json.dumps(row), flush=True)
        rows.append(row)
    write_report(
        args.out,
        f"Our NSGA-II against pymoo {pymoo.__version__}'s NSGA2: final hypervolume (reference point {REFERENCE} "
        f"in every objective) after {GENERATIONS} generations of {POPULATION}, median over {args.seeds} seeds",
        f"evo/benchmarks/compare_pymoo.py --seeds {args.seeds}",
        table(rows),
        rows,
    )
    print(table(rows))


if __name__ == "__main__":
    sys.exit(main())
