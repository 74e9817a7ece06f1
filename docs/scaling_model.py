#!/usr/bin/env python3
"""The scaling model of docs/scaling.md: a discrete-event simulation of `optimizer --mpi` on P workers.

What it models (the optimizer's real scheduling, see gaitopt/src/session/runner.rs and evaluate/mpi.rs):
- a study of R independent runs x G generations; a generation of a run is n evaluations that can run at
  once, then a barrier (the GA needs every result), then s seconds of serial work on rank 0 (GA
  bookkeeping and the run's checkpoint file) before the run's next generation is queued;
- K = ceil(2P / population) runs are in progress at once (session::parallel_runs), the next run starts
  when one finishes;
- one FIFO queue on rank 0; a free worker takes the oldest task (pull-based), and holds it for the
  evaluation's time plus m seconds of messaging; rank 0's main thread hands out at most one task every d
  seconds (it serves every message of the job);
- efficiency = T_plain(1) / (P T(P)), T_plain(1) the same study without MPI (no messaging) on one core;
- evaluation times: a share `full` of the evaluations simulate the whole duration (t_max seconds), the rest
  fall and end early, uniformly between 10 % and 100 % of t_max; `full` is set so that the mean is t_mean.

Usage: python3 docs/scaling_model.py [--t-mean 0.060 --t-max 0.075 --serial 0.002 --msg 0.0002 ...]
Pure standard library; deterministic (seeded).
"""

import argparse
import heapq
import math
import random


def simulate(P, R, G, n, pop, t_mean, t_max, serial, msg, dispatch, seed=1):
    """Wall time (s) of the study on P workers, and the sum of evaluation times (s)."""
    rng = random.Random(seed)
    # Share of full-length evaluations giving the mean: full * t_max + (1 - full) * 0.55 * t_max = t_mean.
    full = min(1.0, max(0.0, (t_mean / t_max - 0.55) / 0.45))

    def eval_time():
        if rng.random() < full:
            return t_max
        return t_max * rng.uniform(0.1, 1.0)

    K = max(1, min(R, math.ceil(2 * P / pop)))
    t = 0.0
    free = P
    queue = []  # FIFO of run ids, one entry per task
    qhead = 0
    left = {}  # run -> evaluations of its current generation not finished
    gen = {}  # run -> generation index
    events = []  # (time, kind, run)
    next_run = 0
    done_runs = 0
    work = 0.0
    last_dispatch = -1e9

    def start_generation(run, at):
        heapq.heappush(events, (at, 1, run))  # tasks become available after the serial work

    for _ in range(K):
        gen[next_run] = 0
        start_generation(next_run, 0.0)
        next_run += 1

    while done_runs < R:
        # Hand tasks to free workers.
        while free > 0 and qhead < len(queue):
            run = queue[qhead]
            qhead += 1
            start = max(t, last_dispatch + dispatch)
            last_dispatch = start
            d = eval_time()
            work += d
            free -= 1
            heapq.heappush(events, (start + d + msg, 0, run))
        t, kind, run = heapq.heappop(events)
        if kind == 1:  # a generation's tasks are queued
            left[run] = n
            queue.extend([run] * n)
            continue
        free += 1
        left[run] -= 1
        if left[run] > 0:
            continue
        gen[run] += 1
        if gen[run] < G:
            start_generation(run, t + serial)
            continue
        done_runs += 1
        if next_run < R:
            gen[next_run] = 0
            start_generation(next_run, t + serial)
            next_run += 1
        if qhead > 100000:
            queue = queue[qhead:]
            qhead = 0
    return t, work


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=int, default=60, help="runs in the study (30 per method x 2)")
    p.add_argument("--generations", type=int, default=50)
    p.add_argument("--population", type=int, default=50)
    p.add_argument("--evals", type=int, default=46, help="evaluations per generation (measured 45.9)")
    p.add_argument("--t-mean", type=float, default=0.060, help="mean evaluation time (s)")
    p.add_argument("--t-max", type=float, default=0.075, help="longest evaluation time (s)")
    p.add_argument("--serial", type=float, default=0.002, help="serial work per generation (s)")
    p.add_argument("--msg", type=float, default=0.0002, help="messaging per evaluation at a worker (s)")
    p.add_argument("--dispatch", type=float, default=0.00002, help="rank 0 time per evaluation (s)")
    p.add_argument("--cores", type=int, nargs="*", default=[2, 64, 256, 1024])
    a = p.parse_args()
    args = (a.runs, a.generations, a.evals, a.population, a.t_mean, a.t_max, a.serial, a.msg, a.dispatch)
    # The reference: the plain run (no MPI, so no messaging) on one core.
    t1, work = simulate(1, *args[:-2], 0.0, 0.0)
    print(f"plain run on one core: {t1:.0f} s ({t1 / 3600:.2f} h); evaluation work {work:.0f} s")
    print("| cores | runs at once | wall time (s) | efficiency |")
    print("|---|---|---|---|")
    for P in a.cores:
        t, _ = simulate(P, *args)
        K = max(1, min(a.runs, math.ceil(2 * P / a.population)))
        print(f"| {P} | {K} | {t:.1f} | {100 * t1 / (P * t):.0f} % |")


if __name__ == "__main__":
    main()
