"""Short form of the cross-checks of evo's CMA-ES against pycma and NSGA-II against pymoo.

The full tables (30 seeds, every case) are commands: evo/benchmarks/compare_pycma.py and compare_pymoo.py,
with their results in evo/benchmarks/pycma.md and pymoo.md. Here a few seeds per case run live on both sides
with the same code. With 5 seeds the median of a unimodal case scatters by about 5 % and the restart cases
by a factor of 2, hence the tolerances below, wider than the full tables' 20 % (CMA-ES) and 2 % (NSGA-II);
the seeds are fixed, so each check is deterministic.
"""

import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "evo", "benchmarks"))

import compare_pycma  # noqa: E402
import compare_pymoo  # noqa: E402

SEEDS = 5

# pycma's constraint handler asks for an optional package we do not need.
pytestmark = pytest.mark.filterwarnings("ignore:.*moarchiving")
NSGA2_SEEDS = 3


@pytest.fixture(scope="module", autouse=True)
def benchmark_binary():
    compare_pycma.build_benchmark()


def case(name):
    return next(c for c in compare_pycma.all_cases() if c.name == name)


@pytest.mark.parametrize("name", ["sphere-7", "ellipsoid-7", "rosenbrock-7"])
def test_cmaes_matches_pycma_on_unimodal_functions(name):
    row = compare_pycma.compare(case(name), SEEDS)
    assert row["ours_success"] == 1.0 and row["pycma_success"] == 1.0, row
    assert 0.75 <= row["ratio"] <= 1.25, row


def test_cmaes_restarts_on_rastrigin_are_no_worse_than_pycma():
    row = compare_pycma.compare(case("rastrigin-7-ipop"), SEEDS)
    assert row["ours_success"] >= row["pycma_success"], row
    assert row["ratio"] <= 1.5, row


@pytest.mark.parametrize("name", ["g06", "g09"])
def test_cmaes_reaches_the_constrained_optima_no_later_than_pycma(name):
    row = compare_pycma.compare(case(name), SEEDS)
    assert row["ours_success"] == 1.0, row
    assert row["ratio"] <= 1.2, row


@pytest.mark.parametrize("problem", ["zdt1", "dtlz2"])
def test_nsga2_hypervolume_matches_pymoo(problem):
    row = compare_pymoo.compare(problem, NSGA2_SEEDS)
    assert abs(row["ratio"] - 1.0) <= 0.02, row
