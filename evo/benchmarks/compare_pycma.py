#!/usr/bin/env python3
"""Our CMA-ES (evo::cmaes) against pycma on the same test problems, same start distribution and budget.

For every case, both optimizers run on independent seeds and stop at the target: 1e-8 on sphere, ellipsoid,
Rosenbrock and Rastrigin (minimum 0), the known optimum within 1e-4 (relative) on g06 and g09. The table
gives the median number of objective evaluations to the target (a run that never reaches it counts as
infinite), the success rate, and our median over pycma's.

Both start every run (and restart) at a mean drawn uniformly in the box, with the step size a quarter of the
bound range, pycma's BoundTransform (ours: evo::cmaes::BoundTransform) and at most 9 restarts. pycma runs
with its defaults otherwise (`eval_final_mean` off, so it spends no extra evaluation per restart); on g06 and
g09 pycma handles the constraints by its augmented Lagrangian (`cma.fmin_con2`), ours by Deb's rules in the
ranking (infeasible samples are not evaluated, which is why ours needs far fewer objective evaluations there).

    .venv/bin/python evo/benchmarks/compare_pycma.py              # the full table: 30 seeds, writes pycma.md
    .venv/bin/python evo/benchmarks/compare_pycma.py --seeds 5 --cases sphere-7,rastrigin-7-ipop

The test suite runs a short form (tests/test_evo_crosscheck.py).
"""

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass

import cma
import numpy as np

from benchmark_io import HERE, build_benchmark, run_benchmark, write_report

TARGET = 1e-8
CONSTRAINED_TOLERANCE = 1e-4
SIGMA0 = 0.25
MAX_RESTARTS = 9


# --- test functions, vectorized over rows ---------------------------------------------------------------

def sphere(X):
    return np.sum(X * X, axis=1)


def ellipsoid(X):
    n = X.shape[1]
    return np.sum(10.0 ** (6.0 * np.arange(n) / (n - 1)) * X * X, axis=1)


def rosenbrock(X):
    return np.sum(100.0 * (X[:, :-1] ** 2 - X[:, 1:]) ** 2 + (1.0 - X[:, :-1]) ** 2, axis=1)


def rastrigin(X):
    return 10.0 * X.shape[1] + np.sum(X * X - 10.0 * np.cos(2.0 * np.pi * X), axis=1)


FUNCTIONS = {"sphere": sphere, "ellipsoid": ellipsoid, "rosenbrock": rosenbrock, "rastrigin": rastrigin}


def g06(x):
    return (x[0] - 10.0) ** 3 + (x[1] - 20.0) ** 3


def g06_constraints(x):
    return [
        -((x[0] - 5.0) ** 2) - (x[1] - 5.0) ** 2 + 100.0,
        (x[0] - 6.0) ** 2 + (x[1] - 5.0) ** 2 - 82.81,
    ]


def g09(x):
    return ((x[0] - 10) ** 2 + 5 * (x[1] - 12) ** 2 + x[2] ** 4 + 3 * (x[3] - 11) ** 2 + 10 * x[4] ** 6
            + 7 * x[5] ** 2 + x[6] ** 4 - 4 * x[5] * x[6] - 10 * x[5] - 8 * x[6])


def g09_constraints(x):
    return [
        -127 + 2 * x[0] ** 2 + 3 * x[1] ** 4 + x[2] + 4 * x[3] ** 2 + 5 * x[4],
        -282 + 7 * x[0] + 3 * x[1] + 10 * x[2] ** 2 + x[3] - x[4],
        -196 + 23 * x[0] + x[1] ** 2 + 6 * x[5] ** 2 - 8 * x[6],
        4 * x[0] ** 2 + x[1] ** 2 - 3 * x[0] * x[1] + 2 * x[2] ** 2 + 5 * x[5] - 11 * x[6],
    ]


CONSTRAINED = {
    "g06": (g06, g06_constraints, [13.0, 0.0], [100.0, 100.0], -6961.81388),
    "g09": (g09, g09_constraints, [-10.0] * 7, [10.0] * 7, 680.6300574),
}


@dataclass
class Case:
    """One row of the table."""

    name: str
    problem: str
    dim: int = 0
    restarts: str = "ipop"
    max_evaluations: int = 0

    @property
    def half_width(self):
        return 5.12 if self.problem == "rastrigin" else 5.0


def all_cases():
    cases = []
    for dim in (7, 20):
        budget = 300_000 if dim == 7 else 2_000_000
        for function in ("sphere", "ellipsoid", "rosenbrock"):
            cases.append(Case(f"{function}-{dim}", function, dim, "ipop", budget))
        for restarts in ("ipop", "bipop"):
            cases.append(Case(f"rastrigin-{dim}-{restarts}", "rastrigin", dim, restarts, budget))
    cases += [Case("g06", "g06"), Case("g09", "g09")]
    return cases


# --- the two sides ----------------------------------------------------------------------------------------

def ours(case, seeds):
    """Evaluations to the target of our CMA-ES for seeds 0..seeds-1 (None where it was not reached)."""
    if case.problem in CONSTRAINED:
        args = ["cmaes-constrained", case.problem, f"0..{seeds}"]
    else:
        args = ["cmaes", case.problem, str(case.dim), case.restarts, f"0..{seeds}",
                str(case.max_evaluations)]
    rows = run_benchmark(args)
    return [row["evaluations"] if row["reached"] else None for row in rows]


class Reached(Exception):
    """Raised by the counting objective once a feasible solution at the target was evaluated."""


def pycma_unconstrained(case, seed):
    f = FUNCTIONS[case.problem]
    h = case.half_width
    rng = np.random.RandomState(10_000 + seed)
    options = {
        "bounds": [-h, h], "ftarget": TARGET, "seed": seed + 1, "verbose": -9,
        "maxfevals": case.max_evaluations, "eval_final_mean": False,
    }
    es = cma.fmin2(None, lambda: rng.uniform(-h, h, case.dim), SIGMA0 * 2 * h, options,
                   restarts=MAX_RESTARTS, bipop=case.restarts == "bipop",
                   parallel_objective=lambda X: list(f(np.asarray(X))))[1]
    return es.result.evaluations if es.result.fbest <= TARGET else None


def pycma_constrained(case, seed):
    f, g, lower, upper, optimum = CONSTRAINED[case.problem]
    target = optimum + CONSTRAINED_TOLERANCE * abs(optimum)
    lower, upper = np.array(lower), np.array(upper)
    rng = np.random.RandomState(10_000 + seed)
    count = [0]

    def counted(x):
        count[0] += 1
        value = f(x)
        if value <= target and all(c <= 0 for c in g(x)):
            raise Reached
        return value

    options = {"bounds": [list(lower), list(upper)], "CMA_stds": list(upper - lower), "seed": seed + 1,
               "verbose": -9, "maxfevals": 200_000, "eval_final_mean": False}
    try:
        cma.fmin_con2(counted, lambda: rng.uniform(lower, upper), SIGMA0, constraints=g,
                      options=options, restarts=MAX_RESTARTS)
    except Reached:
        return count[0]
    return None


def pycma_side(case, seeds):
    run = pycma_constrained if case.problem in CONSTRAINED else pycma_unconstrained
    return [run(case, seed) for seed in range(seeds)]


# --- statistics -------------------------------------------------------------------------------------------

def median(evaluations):
    """Median with unsuccessful runs as infinity."""
    values = sorted(math.inf if e is None else e for e in evaluations)
    k = len(values)
    return values[k // 2] if k % 2 else 0.5 * (values[k // 2 - 1] + values[k // 2])


def success(evaluations):
    return sum(e is not None for e in evaluations) / len(evaluations)


def compare(case, seeds):
    start = time.time()
    ours_evals = ours(case, seeds)
    ours_time = time.time() - start
    start = time.time()
    theirs = pycma_side(case, seeds)
    pycma_time = time.time() - start
    ratio = median(ours_evals) / median(theirs)
    return {
        "case": case.name, "seeds": seeds,
        "ours_median": median(ours_evals), "pycma_median": median(theirs), "ratio": ratio,
        "ours_success": success(ours_evals), "pycma_success": success(theirs),
        "ours_seconds": ours_time, "pycma_seconds": pycma_time,
        "ours": ours_evals, "pycma": theirs,
    }


def table(rows):
    lines = [
        "| case | ours: median evaluations | pycma: median evaluations | ours / pycma | success ours | success pycma |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['ours_median']:.0f} | {r['pycma_median']:.0f} | {r['ratio']:.2f} "
            f"| {r['ours_success']:.0%} | {r['pycma_success']:.0%} |"
        )
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--cases", default="", help="comma-separated case names (default: all)")
    parser.add_argument("--out", default=os.path.join(HERE, "pycma.md"))
    args = parser.parse_args()
    cases = all_cases()
    if args.cases:
        wanted = args.cases.split(",")
        cases = [c for c in cases if c.name in wanted]
    build_benchmark()
    rows = []
    for case in cases:
        row = compare(case, args.seeds)
        print(json.dumps(row), flush=True)
        rows.append(row)
    write_report(
        args.out,
        f"Our CMA-ES against pycma {cma.__version__}: evaluations to the target, median over {args.seeds} seeds",
        f"evo/benchmarks/compare_pycma.py --seeds {args.seeds}" + (f" --cases {args.cases}" if args.cases else ""),
        table(rows),
        rows,
    )
    print(table(rows))


if __name__ == "__main__":
    sys.exit(main())
