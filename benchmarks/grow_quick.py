"""Minimal growth loop for measuring the engine (not the real protocol: growth.py).

Insert grain k at x = U(-noise, noise) (numpy default_rng(seed)), at the lowest
height with zero overlap against the pile and the floor plus clearance 0.01,
radius alternating 1.0 / 1.4 starting small, mass 1 / 1.96; then relax.

    python benchmarks/grow_quick.py --n 1000 --mu 1.0 [--threads 1] [--floor fixed]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from taichipile.growth import insertion_height
from taichipile.params import GrainModel, Relaxation


def grow(n, model, relax, seed=0, threads=None, verbose=False, engine=None):
    from taichipile.engine import Engine, init

    if threads is not None:
        init(threads=threads)
    rng = np.random.default_rng(seed)
    eng = engine or Engine(model, relax, capacity=min(n, 256))
    xs = np.zeros((0,))
    ys = np.zeros((0,))
    rads = np.zeros((0,))
    reports = []
    for k in range(n):
        large = k % 2 == 1
        r = model.radius_large if large else model.radius_small
        m = model.mass_large if large else model.mass_small
        if k == 0:
            x0, y0 = 0.0, r
        else:
            x0 = float(rng.uniform(-0.1, 0.1))
            y0 = insertion_height(x0, r, np.column_stack([xs, ys]), rads, 0.01)
        eng.add_grain(x0, y0, r, m)
        rep = eng.relax()
        reports.append(rep)
        if verbose and (k + 1) % 100 == 0:
            print(k + 1, rep.iterations, f"{rep.max_force:.2e}", rep.stop_reason, flush=True)
        if not rep.converged:
            print("NOT CONVERGED", k, rep)
        st_x = eng.positions()
        xs, ys = st_x[:, 0], st_x[:, 1]
        rads = np.append(rads, r)
    return eng, reports


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--mu", type=float, default=1.0)
    ap.add_argument("--floor", default=GrainModel().floor)
    ap.add_argument("--tol", type=float, default=1e-4)
    ap.add_argument("--dt", type=float, default=None)
    ap.add_argument("--dt-max", type=float, default=None)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-v", action="store_true")
    ap.add_argument("--set", nargs="*", default=[], help="more Relaxation fields, k=v")
    a = ap.parse_args()
    model = GrainModel(mu=a.mu, floor=a.floor)
    kw = {"tol": a.tol}
    if a.dt is not None:
        kw["dt"] = a.dt
    if a.dt_max is not None:
        kw["dt_max"] = a.dt_max
    for item in a.set:
        k, v = item.split("=")
        try:
            kw[k] = int(v)
        except ValueError:
            try:
                kw[k] = float(v)
            except ValueError:
                kw[k] = v
    relax = Relaxation(**kw)
    t0 = time.perf_counter()
    c0 = time.process_time()
    eng, reps = grow(a.n, model, relax, a.seed, a.threads, a.v)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    its = np.array([r.iterations for r in reps])
    st = eng.state()
    print(
        json.dumps(
            {
                "n": a.n,
                "set": a.set,
                "mu": a.mu,
                "floor": a.floor,
                "wall_s": round(wall, 2),
                "cpu_s": round(cpu, 2),
                "relax_s": round(sum(r.seconds for r in reps), 2),
                "iters_median": float(np.median(its)),
                "iters_p90": float(np.percentile(its, 90)),
                "iters_max": int(its.max()),
                "iters_total": int(its.sum()),
                "not_converged": int(sum(not r.converged for r in reps)),
                "rebuilds": int(sum(r.rebuilds for r in reps)),
                "slips": int(sum(r.slips for r in reps)),
                "contacts": len(st.contacts),
                "floor_contacts": len(st.floor),
                "height": float((st.x[:, 1] + st.radius).max()),
                "width": float(st.x[:, 0].max() - st.x[:, 0].min()),
            }
        )
    )


if __name__ == "__main__":
    main()
