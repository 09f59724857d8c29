"""Length scales and the Pade law (taichipile.theory.lengths)."""

import math

import numpy as np
import pytest

from taichipile import theory as th


def test_pile_geometry():
    N, phi = 1000.0, 0.36
    z, L = th.z_max(N, phi), th.edge_length(N, phi)
    assert z * z / math.tan(phi) == pytest.approx(N)  # triangle of area N lambda^2
    assert L * math.sin(phi) == pytest.approx(z)


def test_ratio_R_and_its_small_angle_law():
    N, phi, a = 3000.0, 0.3, 0.4
    closed = (
        2 ** (a / 2) * N ** ((a - 1) / 2) / (math.sin(2 * phi) ** (a / 2) * math.tan(phi) ** 0.5)
    )
    assert th.surface_ratio(N, phi, a) == pytest.approx(closed, rel=1e-14)
    # eq. (Rint): R -> N^(-1/4) phi^(-3/4) as phi -> 0 at alpha = 1/2
    for phi in (1e-2, 1e-3):
        ratio = th.surface_ratio(N, phi) / (N**-0.25 * phi**-0.75)
        assert abs(ratio - 1) < phi


def test_phi_c():
    for N in (10.0, 1e3, 1e6):
        pc = th.phi_c(N)
        assert th.surface_ratio(N, pc) == pytest.approx(1.0, rel=1e-12)
        assert th.phi_c(N, method="small-angle") == pytest.approx(N ** (-1 / 3))
    # the two agree better and better as N grows (phi_c -> 0)
    rel = [abs(th.phi_c(N) / th.phi_c(N, method="small-angle") - 1) for N in (1e2, 1e4, 1e6)]
    assert rel[0] > rel[1] > rel[2]
    # no root for N <= 2 at alpha = 1/2: R > 1 at every phi < pi/4
    assert th.phi_c(1.5) is None and th.phi_c(2.5) is not None
    # at phi_c the angle fluctuation of eq. (finW) is of the order of phi_c (small angles)
    N = 1e9
    assert th.delta_phi(N, th.phi_c(N)) == pytest.approx(th.phi_c(N), rel=1e-3)


def test_S_m():
    # eq. (finsm) at N ~ 1000 gives S_m ~ 0.87, not the 0.8 quoted; 0.8 needs N ~ 200
    assert th.S_m(1000, 0.36) == pytest.approx(0.86525, abs=1e-5)
    assert th.S_m(1000, math.pi / 9) == pytest.approx(0.86611, abs=1e-5)
    n08 = th.N_for_S_m(0.8, 0.36)
    assert 190 < n08 < 220 and th.S_m(n08, 0.36) == pytest.approx(0.8, rel=1e-12)
    assert 0.0 < th.S_m(1, 0.36) < 1.0


def test_pade():
    assert th.pade_C2(2.5, math.radians(24)) == pytest.approx(2.5 / math.tan(math.radians(24)))
    rng = np.random.default_rng(3)
    mu = np.array([0.01, 0.03, 0.1, 0.2, 0.5, 1.0, 2.0, 4.0])
    err = 0.005 + 0.02 * th.pade_tanphi(mu, 2.5, 5.6)
    pulls = []
    for _ in range(40):
        y = th.pade_tanphi(mu, 2.5, 5.6) + err * rng.standard_normal(mu.size)
        f = th.fit_pade(mu, y, err)
        pulls.append(((f.C1 - 2.5) / f.C1_err, (f.C2 - 5.6) / f.C2_err))
        assert f.phi_max == pytest.approx(math.atan(f.C1 / f.C2))
    pulls = np.array(pulls)
    # the quoted errors are honest: the pulls have unit spread
    assert np.all(np.abs(np.std(pulls, axis=0) - 1) < 0.35)
    assert np.all(np.abs(np.mean(pulls, axis=0)) < 0.5)


def test_bad_inputs():
    with pytest.raises(ValueError, match=r"N=.*\[1.0, inf\)"):
        th.S_m(0.5, 0.3)
    with pytest.raises(ValueError, match="N="):
        th.phi_c(0)
    with pytest.raises(ValueError, match="phi="):
        th.z_max(100, 0.9)
    with pytest.raises(ValueError, match="phi_max"):
        th.pade_C2(2.5, 0.0)
    with pytest.raises(ValueError, match="C1"):
        th.pade_C2(-1.0, 0.4)
    with pytest.raises(ValueError, match="alpha"):
        th.surface_ratio(100, 0.3, 1.0)
    with pytest.raises(ValueError, match="err"):
        th.fit_pade([0.1, 0.2, 0.3], [0.2, 0.3, 0.35], [0.01, 0.0, 0.01])
