"""Section 8 of the engine issue: stiff and extreme cases either converge or stop with a
clear report; never NaN, never a hang (every case runs under an iteration cap)."""

import numpy as np
import pytest

import taichipile as tp

KN = 0.1
CASES = {
    "mu=0": {"mu": 0.0},
    "mu=1e-3": {"mu": 1e-3},
    "mu=100": {"mu": 100.0},
    "k_t=0": {"k_t": 0.0},
    "k_t=k_n": {"k_t": KN},
    "k_t=10k_n": {"k_t": 10 * KN},
    "stiff k_n x100": {"k_n": 100 * KN, "k_t": 100 * 0.05},
    "deep g x50": {"g": 0.05},
    "monodisperse": {"radius_large": 1.0, "mass_large": 1.0},
    "size ratio 3": {"radius_large": 3.0, "mass_large": 9.0},
    "no noise": {"noise": 0.0},
    "frictionless floor": {"mu_floor": 0.0, "floor": "rolling"},
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_extreme_case_ends_cleanly(case):
    pile = tp.grow(n=25, seed=1, max_iter=300_000, **CASES[case])
    assert pile.n == 25
    for arr in (pile.x, pile.theta, pile.contacts.force, pile.floor.force):
        assert np.all(np.isfinite(arr)), f"{case}: non-finite state"
    conv = pile.log["converged"]
    # a converged relaxation really is balanced, judged from the stored forces alone
    if conv[-1]:
        f = pile.net_forces()
        free = ~pile.fixed
        resid = np.hypot(*f[free].T) / (pile.mass[free] * pile.params.model.g)
        assert resid.max() < pile.params.relax.tol * 1.0001
    # a relaxation that did not converge says why
    assert set(pile.log["stop_reason"][~conv]) <= {"max_iter", "stalled", "dt_min"}
    assert set(pile.log["stop_reason"][conv]) <= {"converged"}
