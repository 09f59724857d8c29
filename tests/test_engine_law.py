"""The contact law against hand computations (two grains, a grain on the floor, slips)."""

from __future__ import annotations

import numpy as np
import pytest

from taichipile.params import GrainModel, Relaxation

KN, KT = 0.1, 0.05


def make(ti_backend, model=None, **relax):
    from taichipile.engine import Engine

    return Engine(model or GrainModel(), Relaxation(**relax), capacity=8)


def pair_engine(ti_backend, d=1.8, r=(1.0, 1.0), **model):
    """Two grains in the air (no floor contact), centres (0, 10) and (d, 10)."""
    eng = make(ti_backend, GrainModel(**model))
    eng.add_grain(0.0, 10.0, r[0], 1.0)
    eng.add_grain(d, 10.0, r[1], 1.0)
    eng.displace(np.zeros((2, 2)), np.zeros(2))  # first evaluation: the contact forms
    return eng


def test_two_grains_normal_and_tangential_force(ti_backend):
    eng = pair_engine(ti_backend)
    s = eng.state()
    assert list(s.contacts.i) == [0] and list(s.contacts.j) == [1]
    assert s.contacts.overlap[0] == pytest.approx(0.2, abs=1e-15)
    # normal only so far: on grain 0 from grain 1, -K_N delta n with n = (1, 0)
    np.testing.assert_allclose(s.contacts.force[0], [-KN * 0.2, 0.0], atol=1e-15)
    assert s.contacts.spring[0] == 0.0
    # slide grain 1 up by 0.01 (along t_hat = perp(n) = (0, 1)), no rotation
    eng.displace(np.array([[0.0, 0.0], [0.0, 0.01]]), np.zeros(2))
    s = eng.state()
    dvec = np.array([1.8, 0.01])
    dist = np.linalg.norm(dvec)
    n = dvec / dist
    that = np.array([-n[1], n[0]])
    t = np.array([0.0, 0.01]) @ that
    assert s.contacts.spring[0] == pytest.approx(t, rel=1e-12)
    expect = -KN * (2.0 - dist) * n + KT * t * that
    np.testing.assert_allclose(s.contacts.force[0], expect, rtol=1e-12, atol=1e-16)
    F, tau = eng.forces()
    g = GrainModel().g
    # Newton's third law: the contact forces cancel exactly
    np.testing.assert_array_equal(F[0] + F[1], [0.0, -2 * g])
    # torques: r_i K_T t on both grains (same sign: the pair is sheared)
    np.testing.assert_allclose(tau, [1.0 * KT * t, 1.0 * KT * t], rtol=1e-12)


def test_rotation_loads_spring_with_radius_lever_arm(ti_backend):
    eng = pair_engine(ti_backend, d=2.2, r=(1.0, 1.4))
    eng.displace(np.zeros((2, 2)), np.array([0.01, 0.0]))
    s = eng.state()
    assert s.contacts.spring[0] == pytest.approx(-1.0 * 0.01, rel=1e-12)
    eng.displace(np.zeros((2, 2)), np.array([0.0, 0.01]))
    s = eng.state()
    assert s.contacts.spring[0] == pytest.approx(-1.0 * 0.01 - 1.4 * 0.01, rel=1e-12)
    F, tau = eng.forces()
    t = s.contacts.spring[0]
    np.testing.assert_allclose(tau, [1.0 * KT * t, 1.4 * KT * t], rtol=1e-12)


def test_sliding_loads_spring_and_rolling_does_not(ti_backend):
    s_step = 1e-3
    # grain 1 on top of grain 0: n = (0, 1), t_hat = (-1, 0)
    for mode in ("slide", "roll"):
        eng = make(ti_backend, GrainModel(mu=10.0))
        eng.add_grain(0.0, 10.0, 1.0, 1.0)
        eng.add_grain(0.0, 11.8, 1.4, 1.96)
        eng.displace(np.zeros((2, 2)), np.zeros(2))
        for _ in range(20):
            dx = np.array([[0.0, 0.0], [-s_step, 0.0]])
            dth = np.array([0.0, s_step / 1.4 if mode == "roll" else 0.0])
            eng.displace(dx, dth)
        t = eng.state().contacts.spring[0]
        if mode == "slide":
            assert t == pytest.approx(20 * s_step, rel=1e-3)
        else:
            assert abs(t) < 1e-4 * 20 * s_step


@pytest.mark.parametrize("floor", ["rolling", "gripping"])
def test_grain_on_floor(ti_backend, floor):
    m = GrainModel(floor=floor)
    kn_f, kt_f, g = m.kn_f, m.kt_f, m.g
    eng = make(ti_backend, m)
    eng.add_grain(0.0, 0.9, 1.0, 1.0)
    eng.displace(np.zeros((1, 2)), np.zeros(1))
    s = eng.state()
    assert list(s.floor.i) == [0]
    assert s.floor.overlap[0] == pytest.approx(0.1, rel=1e-12)
    np.testing.assert_allclose(s.floor.force[0], [0.0, kn_f * 0.1], rtol=1e-12)
    # slide by 0.01 without rotation: both readings load the floor spring
    eng.displace(np.array([[0.01, 0.0]]), np.zeros(1))
    F, tau = eng.forces()
    np.testing.assert_allclose(F[0], [-kt_f * 0.01, kn_f * 0.1 - g], rtol=1e-12)
    lever = 1.0 if floor == "rolling" else 0.0
    np.testing.assert_allclose(tau[0], lever * 1.0 * -kt_f * 0.01, rtol=1e-12, atol=1e-18)
    # roll by 0.01 (rotation -0.01 / r: the contact point does not slip)
    eng.displace(np.array([[0.01, 0.0]]), np.array([-0.01]))
    t = eng.state().floor.spring[0]
    if floor == "rolling":
        assert t == pytest.approx(0.01, rel=1e-12)  # unchanged by rolling
    else:
        assert t == pytest.approx(0.02, rel=1e-12)  # gripping: rolling loads it too


@pytest.mark.parametrize("rule, keep", [("retain", 0.8), ("cap", 1.0)])
def test_slip_rule_keeps_fraction_of_coulomb_limit(ti_backend, rule, keep):
    mu = 0.1
    eng = pair_engine(ti_backend, mu=mu, slip_rule=rule)
    lim = mu * KN * 0.2  # Coulomb limit, |f_T| <= mu K_N delta
    # small steps: load until the first slip
    slipped = False
    for _ in range(200):
        before = eng.counters()["slips"]
        eng.displace(np.array([[0.0, 0.0], [0.0, 1e-3]]), np.zeros(2))
        s = eng.state()
        ft = KT * abs(s.contacts.spring[0])
        lim = mu * KN * s.contacts.overlap[0]
        assert ft <= lim * (1 + 1e-12) + 1e-12
        if eng.counters()["slips"] > before:
            assert ft == pytest.approx(keep * lim, rel=1e-12)
            slipped = True
            break
    assert slipped
    # one huge step (far beyond the limit): the force still ends at keep * limit
    before = eng.counters()["slips"]
    eng.displace(np.array([[0.0, 0.0], [0.0, 0.15]]), np.zeros(2))
    s = eng.state()
    assert eng.counters()["slips"] == before + 1
    lim = mu * KN * s.contacts.overlap[0]
    assert KT * abs(s.contacts.spring[0]) == pytest.approx(keep * lim, rel=1e-12)


def test_slip_tolerance_spares_vanishing_overlap(ti_backend):
    """A contact at round-off overlap carrying a round-off spring does not slip."""
    rel = Relaxation()
    eps = rel.slip_eps * rel.tol * 1.0 * GrainModel().g
    eng = pair_engine(ti_backend, d=2.0 - 1e-14)
    eng.displace(np.array([[0.0, 0.0], [0.0, 0.2 * eps / KT]]), np.zeros(2))
    assert eng.counters()["slips"] == 0
    assert eng.state().contacts.spring[0] != 0.0


def test_contact_opens_and_drops_spring(ti_backend):
    eng = pair_engine(ti_backend)
    eng.displace(np.array([[0.0, 0.0], [0.0, 0.01]]), np.zeros(2))
    assert eng.state().contacts.spring[0] != 0.0
    for _ in range(2):
        eng.displace(np.array([[0.0, 0.0], [0.15, 0.0]]), np.zeros(2))
    s = eng.state()
    assert len(s.contacts) == 0
    eng.displace(np.array([[0.0, 0.0], [-0.15, 0.0]]), np.zeros(2))
    s = eng.state()
    assert len(s.contacts) == 1 and s.contacts.spring[0] == 0.0  # created afresh at 0


def test_energy_change_equals_minus_work(ti_backend):
    """dE (springs + m g y) = -(work of the forces and torques) along a path, no slips."""
    rng = np.random.default_rng(3)
    eng = make(ti_backend, GrainModel(mu=50.0))
    eng.add_grain(0.0, 0.95, 1.0, 1.0)
    eng.add_grain(2.2, 1.3, 1.4, 1.96)
    eng.add_grain(1.0, 2.6, 1.0, 1.0)
    eng.displace(np.zeros((3, 2)), np.zeros(3))
    # load the tangential springs first
    for _ in range(5):
        eng.displace(rng.normal(0, 2e-3, (3, 2)), rng.normal(0, 2e-3, 3))
    assert np.all(np.abs(eng.state().contacts.spring) > 0)
    e0 = eng.energy()
    F0, T0 = eng.forces()
    work = 0.0
    for _ in range(200):
        dx = rng.normal(0, 1e-4, (3, 2))
        dth = rng.normal(0, 1e-4, 3)
        eng.displace(dx, dth)
        F1, T1 = eng.forces()
        work += np.sum(0.5 * (F0 + F1) * dx) + np.sum(0.5 * (T0 + T1) * dth)
        F0, T0 = F1, T1
    assert eng.counters()["slips"] == 0
    de = eng.energy() - e0
    # the discrete increments use t_hat at the end of each step: error O(step) relative
    assert abs(de + work) < 1e-4 * abs(work)
