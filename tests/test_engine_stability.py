"""Issue 2 section 8: extreme parameters converge (or stop with a reason), never NaN/hang."""

from __future__ import annotations

import numpy as np
import pytest
from engine_helpers import balance, grow

from taichipile.params import GrainModel, Relaxation

CASES = {
    "mu=0": {"mu": 0.0},
    "mu=1e-3": {"mu": 1e-3},
    "mu=100": {"mu": 100.0},
    "kt=0": {"k_t": 0.0},
    "kt=kn": {"k_t": 0.1},
    "kt=10kn": {"k_t": 1.0},
    "kn_x100": {"k_n": 10.0, "k_t": 5.0},
    "g_x50": {"g": 0.05},
    "ratio_1": {"radius_large": 1.0, "mass_large": 1.0},
    "ratio_3": {"radius_large": 3.0, "mass_large": 9.0},
    "frictionless_floor": {"mu_floor": 0.0, "floor": "rolling"},
}


@pytest.mark.parametrize("name", list(CASES))
def test_extreme_parameters_converge(ti_backend, name):
    from taichipile.engine import Engine

    m = GrainModel(**CASES[name])
    eng = Engine(m, Relaxation(max_iter=200_000), capacity=16)
    reps = grow(eng, m, 12, seed=0)
    assert all(r.converged for r in reps), [r.stop_reason for r in reps]
    s = eng.state()
    assert np.isfinite(s.x).all()
    f, _ = balance(s, m.g, floor_torque=True)
    free = ~s.fixed
    assert np.all(np.linalg.norm(f[free], axis=1) / (s.mass[free] * m.g) < 1.0001e-4)


def test_zero_noise_stack_stands(ti_backend):
    from taichipile.engine import Engine

    m = GrainModel(floor="rolling")
    eng = Engine(m, Relaxation(), capacity=16)
    reps = grow(eng, m, 8, seed=0, noise=0.0)
    assert all(r.converged for r in reps)
    s = eng.state()
    assert np.all(s.x[:, 0] == 0.0)  # a perfectly vertical stack stays exactly symmetric
