#!/usr/bin/env python3
"""Compares two sessions run by run and method by method, from their generations.csv files: each finished run's
best fitness (the lowest 'best' of its generations), its simulations and wall time, with Welch's t-test on the best
fitnesses per method (two-sided p from the t distribution, no SciPy needed).

    python3 docs/compare_sessions.py A/generations.csv B/generations.csv [MAX_RUN]

MAX_RUN compares only runs 1..MAX_RUN (e.g. 10 for a 10-run study against the first 10 runs of a 30-run one; the
runs of a seed are the same in both, so run k of A and run k of B start from the same population). Runs still in
progress (a session being written) are left out. Used for the README's survival-scheme and static-margin studies.
"""
import csv
import math
import statistics as st
import sys
from collections import defaultdict

def runs(path, max_run=None):
    best, sims, wall = defaultdict(dict), defaultdict(lambda: defaultdict(int)), defaultdict(dict)
    last = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            run, m, g = int(r["run"]), r["method"], int(r["generation"])
            if max_run and run > max_run: continue
            best[m][run] = min(best[m].get(run, math.inf), float(r["best"]))
            sims[m][run] = max(sims[m][run], int(r["simulations"]))
            last[(m, run)] = max(last.get((m, run), 0), g)
            wall[m][run] = max(wall[m].get(run, 0), float(r["wall_time_s"]))
    # Only finished runs (their last generation written): a session in progress writes each generation.
    done = max(last.values())
    for d in (best, sims, wall):
        for m in d:
            for run in [k for k in d[m] if last[(m, k)] < done]:
                del d[m][run]
    return best, sims, wall

def welch(a, b):
    ma, mb, va, vb = st.mean(a), st.mean(b), st.variance(a), st.variance(b)
    se = math.sqrt(va/len(a) + vb/len(b))
    t = (ma - mb) / se
    df = (va/len(a) + vb/len(b))**2 / ((va/len(a))**2/(len(a)-1) + (vb/len(b))**2/(len(b)-1))
    # two-sided p = I_{df/(df+t^2)}(df/2, 1/2)
    return t, df, betainc(df / 2, 0.5, df / (df + t * t))

def betainc(a, b, x):
    """Regularized incomplete beta I_x(a, b) (continued fraction, modified Lentz)."""
    if x <= 0: return 0.0
    if x >= 1: return 1.0
    if x > (a + 1) / (a + b + 2):
        return 1 - betainc(b, a, 1 - x)
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log(1 - x)) / a
    tiny = 1e-300
    c, d = 1.0, 1 - (a + b) * x / (a + 1)
    d = 1 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 300):
        aa = m * (b - m) * x / ((a - 1 + 2 * m) * (a + 2 * m))
        d = 1 + aa * d; d = 1 / (d if abs(d) > tiny else tiny)
        c = 1 + aa / c; c = c if abs(c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 1 + 2 * m))
        d = 1 + aa * d; d = 1 / (d if abs(d) > tiny else tiny)
        c = 1 + aa / c; c = c if abs(c) > tiny else tiny
        de = d * c; h *= de
        if abs(de - 1) < 1e-14: break
    return front * h

a_path, b_path = sys.argv[1], sys.argv[2]
max_run = int(sys.argv[3]) if len(sys.argv) > 3 else None
A, B = runs(a_path, max_run), runs(b_path, max_run)
for m in sorted(A[0]):
    if m not in B[0] or len(B[0][m]) < 2: print(m, 'not in B yet'); continue
    a, b = list(A[0][m].values()), list(B[0][m].values())
    t, df, p = welch(a, b)
    print(f"{m}: A n={len(a)} best {min(a):.4f} median {st.median(a):.4f} mean {st.mean(a):.4f} SD {st.stdev(a):.4f} | "
          f"B n={len(b)} best {min(b):.4f} median {st.median(b):.4f} mean {st.mean(b):.4f} SD {st.stdev(b):.4f} | "
          f"Welch t={t:.2f} df={df:.1f} p={p:.3g}")
    sa, sb = list(A[1][m].values()), list(B[1][m].values())
    print(f"   simulations per run: A {st.mean(sa):.0f} ({min(sa)}-{max(sa)}), B {st.mean(sb):.0f} ({min(sb)}-{max(sb)})")
    wa, wb = list(A[2][m].values()), list(B[2][m].values())
    print(f"   wall per run (s): A {st.mean(wa):.1f}, B {st.mean(wb):.1f}")
    both = sorted(set(A[0][m]) & set(B[0][m]))
    wins = sum(1 for r in both if B[0][m][r] < A[0][m][r])
    print(f"   runs where B is better (same seed and run): {wins} of {len(both)}")
    if len(both) > 2:
        # Paired: run k of both sessions starts from the same initial population.
        d = [B[0][m][r] - A[0][m][r] for r in both]
        t = st.mean(d) / (st.stdev(d) / math.sqrt(len(d)))
        n = len(d) - 1
        print(f"   paired difference B - A: mean {st.mean(d):+.4f}, t={t:.2f}, df={n}, p={betainc(n / 2, 0.5, n / (n + t * t)):.3g}")
