"""Helpers for the engine tests: an independent growth loop and balance checks (numpy)."""

from __future__ import annotations

import numpy as np


def insert_height(x, y, rad, r_new, x_new, clearance):
    """Lowest centre height at x_new with no overlap against grains and floor, + clearance."""
    ymin = r_new
    if len(x):
        d = x - x_new
        reach = r_new + rad
        m = np.abs(d) < reach
        if m.any():
            ymin = max(ymin, float(np.max(y[m] + np.sqrt(reach[m] ** 2 - d[m] ** 2))))
    return ymin + clearance


def grow(engine, model, n, seed=0, noise=0.1, start=0, rng=None):
    """Grow grains start..n-1 into `engine` (small first, then alternating); reports."""
    rng = np.random.default_rng(seed) if rng is None else rng
    reports = []
    for k in range(start, n):
        large = k % 2 == 1
        r = model.radius_large if large else model.radius_small
        m = model.mass_large if large else model.mass_small
        if k == 0:
            x0, y0 = 0.0, r
        else:
            st = engine.state()
            x0 = float(rng.uniform(-noise, noise))
            y0 = insert_height(st.x[:, 0], st.x[:, 1], st.radius, r, x0, 0.01)
        engine.add_grain(x0, y0, r, m)
        reports.append(engine.relax())
    return reports


def balance(state, g, floor_torque=True):
    """Net force (n, 2) and torque (n,) on every grain from the state arrays alone."""
    n = state.n
    c, fl = state.contacts, state.floor
    f = np.zeros((n, 2))
    f[:, 1] -= state.mass * g
    np.add.at(f, c.i, c.force)
    np.add.at(f, c.j, -c.force)
    np.add.at(f, fl.i, fl.force)
    tq = np.zeros(n)
    d = state.x[c.j] - state.x[c.i]
    nrm = d / np.linalg.norm(d, axis=1)[:, None]
    cross = nrm[:, 0] * c.force[:, 1] - nrm[:, 1] * c.force[:, 0]
    # force f on i acts at x_i + r_i n; -f on j acts at x_j - r_j n
    np.add.at(tq, c.i, state.radius[c.i] * cross)
    np.add.at(tq, c.j, state.radius[c.j] * cross)
    if floor_torque:
        # floor force at (x_i, y_i - r_i): torque r_i F_x
        np.add.at(tq, fl.i, state.radius[fl.i] * fl.force[:, 0])
    return f, tq


def state_arrays(s):
    """Every array of an EngineState, for bit-for-bit comparisons."""
    return {
        "x": s.x,
        "theta": s.theta,
        "radius": s.radius,
        "mass": s.mass,
        "fixed": s.fixed,
        "ci": s.contacts.i,
        "cj": s.contacts.j,
        "co": s.contacts.overlap,
        "cs": s.contacts.spring,
        "cf": s.contacts.force,
        "fi": s.floor.i,
        "fo": s.floor.overlap,
        "fs": s.floor.spring,
        "ff": s.floor.force,
    }


def assert_identical(a, b):
    A, B = state_arrays(a), state_arrays(b)
    for k in A:
        assert A[k].shape == B[k].shape, k
        assert np.array_equal(A[k], B[k]), k
