"""Cost per contact-iteration of the engine vs an in-kernel loop that only sums springs.

Grows a pile with benchmarks/grow_quick.py's protocol (N grains, mu = 1), then times on
that pile, each as a serialized in-kernel loop of S iterations:

* spring-only: normal spring forces summed over the pair list (the baseline);
* pair pass: the engine's full contact law (tangential springs, Coulomb, torques);
* one full FIRE iteration (contacts + floor + residuals + FIRE + move), tol set to 0 so
  that it keeps iterating on the static pile.

    python benchmarks/contact_cost.py --n 1000
"""

import argparse
import json
import time

import taichi as ti

from taichipile.engine import laws as L
from taichipile.engine.kernels import F1, F2, I1, I3, KC, V3


@ti.kernel
def pairs_only(X: V3, F: V3, D: V3, GC: KC, PI: I3, PT: F2, ctl: F1, ist: I1, steps: ti.i32):
    ti.loop_config(serialize=True)
    for _ in range(steps):
        L.pair_pass(X, F, D, GC, PI, PT, ctl, ist, False)


@ti.kernel
def spring_only(X: V3, F: V3, GC: KC, PI: I3, ist: I1, n: ti.i32, steps: ti.i32):
    b = ti.cast(ist[L.I_BUF], ti.i32)
    npair = ti.cast(ist[L.I_NPAIR], ti.i32)
    ti.loop_config(serialize=True)
    for _ in range(steps):
        for i in range(n):
            F[i][0] = 0.0
            F[i][1] = 0.0
        for k in range(npair):
            i = PI[b, k, 0]
            j = PI[b, k, 1]
            ex = X[j][0] - X[i][0]
            ey = X[j][1] - X[i][1]
            d2 = ex * ex + ey * ey
            rs = GC[i][L.K_RAD] + GC[j][L.K_RAD]
            if d2 < rs * rs:
                dist = ti.sqrt(d2)
                fn = 0.1 * (rs - dist) / dist
                F[i][0] -= fn * ex
                F[i][1] -= fn * ey
                F[j][0] += fn * ex
                F[j][1] += fn * ey


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=2000)
    a = ap.parse_args()
    import grow_quick

    from taichipile.params import GrainModel, Relaxation

    eng, _ = grow_quick.grow(a.n, GrainModel(), Relaxation())
    eng._rebuild()
    ist = eng._ist.to_numpy()
    npair = int(ist[L.I_NPAIR])
    touching = len(eng.state().contacts)
    S = a.steps

    def best(fn, *args, rep=3):
        fn(*args)
        ts = []
        for _ in range(rep):
            t = time.perf_counter()
            fn(*args)
            ts.append(time.perf_counter() - t)
        return min(ts) / S

    t_spring = best(spring_only, eng._X, eng._F, eng._GC, eng._PI, eng._ist, eng.n, S)
    t_pairs = best(
        pairs_only, eng._X, eng._F, eng._D, eng._GC, eng._PI, eng._PT, eng._ctl, eng._ist, S
    )
    ctl = eng._ctl.to_numpy()
    ctl[L.P_TOL] = 0.0
    ctl[L.P_MAXIT] = 1e18
    eng._ctl.from_numpy(ctl)
    t_fire = best(eng._K.fire_run, *eng._arrays(), eng.n, S, 1)
    print(
        json.dumps(
            {
                "n": a.n,
                "pairs_in_list": npair,
                "touching": touching,
                "spring_only_ns_per_pair": round(t_spring / npair * 1e9, 2),
                "contact_law_ns_per_pair": round(t_pairs / npair * 1e9, 2),
                "fire_iteration_us": round(t_fire * 1e6, 2),
                "fire_ns_per_pair_iteration": round(t_fire / npair * 1e9, 2),
                "fire_over_spring_only": round(t_fire / t_spring, 2),
                "law_over_spring_only": round(t_pairs / t_spring, 2),
            }
        )
    )


if __name__ == "__main__":
    main()
