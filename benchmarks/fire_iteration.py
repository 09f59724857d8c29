"""CPU time of one FIRE iteration on a grown pile (issue 9's target: at most 32 us at
N = 1000, from 44 us).

Loads the recording, sets tol = 0 (so that FIRE keeps iterating on the static pile) and
times `reps` launches of `steps` iterations each with ``time.process_time`` (1 thread);
prints the median and every figure, in microseconds per iteration. Run it from each
checkout with its own venv, alternately, on the same recording:

    python -c "import taichipile as tp; tp.grow(n=1000, mu=1, seed=0, recording='n1000.h5')"
    for r in 1 2 3; do for d in /work/main .; do
      (cd $d && .venv/bin/python benchmarks/fire_iteration.py n1000.h5); done; done
"""

import sys
import time

import numpy as np

import taichipile as tp
from taichipile.engine import Engine, init


def main() -> None:
    init(threads=1)
    pile = tp.load(sys.argv[1])
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 2000
    reps = int(sys.argv[3]) if len(sys.argv) > 3 else 5
    eng = Engine(pile.params.model, pile.params.relax, capacity=pile.n)
    eng.load_state(pile)
    L = eng._L
    ctl = eng._ctl.to_numpy()
    ctl[L.P_TOL] = 0.0
    ctl[L.P_MAXIT] = 1e18
    eng._ctl.from_numpy(ctl)
    eng._K.fire_run(*eng._arrays(), eng.n, 10, 1)  # compile
    ts = []
    for _ in range(reps):
        c = time.process_time()
        eng._K.fire_run(*eng._arrays(), eng.n, steps, 1)
        ts.append((time.process_time() - c) / steps * 1e6)
    print(f"fire_iteration_us median {np.median(ts):.2f} all {' '.join(f'{t:.2f}' for t in ts)}")


if __name__ == "__main__":
    main()
