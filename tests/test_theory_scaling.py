"""The scaled equations, their inward solution, the propagator and stability (taichipile.theory)."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from taichipile import theory as th

PHI = 0.36
T = math.tan(PHI)


@pytest.fixture(scope="module")
def solutions():
    """The closures the checks run on: tanh at two angles, the two bottom models."""
    cases = {
        "tanh 0.36": (0.36, th.TanhPsi(0.36, 3.0)),
        "tanh pi/9": (math.pi / 9, th.TanhPsi(math.pi / 9, 3.0)),
        "tanh 0.2 beta 1.5": (0.2, th.TanhPsi(0.2, 1.5)),
        "bottom quartic": (0.36, th.BottomPsi(0.36, 0.7)),
        "bottom power": (0.36, th.PowerBottomPsi(0.36, 0.865)),
    }
    return {k: th.solve_from_surface(phi, psi) for k, (phi, psi) in cases.items()}


def _fd(sol, S, h):
    """4th-order central differences of the dense solution (independent of the ODE form)."""

    def f(x):
        return np.array(sol.at(x))

    return (-f(S + 2 * h) + 8 * f(S + h) - 8 * f(S - h) + f(S - 2 * h)) / (12 * h)


def _residual(sol, S, ds):
    t = sol.t
    sxx, sxz, szz = (np.asarray(v) for v in sol.at(S))
    r1 = t * ds[0] + sxz - S * ds[1]  # eq. (final a)
    r2 = t * ds[1] + szz - S * ds[2] - 1.0  # eq. (final b)
    return max(np.max(np.abs(r1)), np.max(np.abs(r2)))


@pytest.mark.parametrize(
    "name", ["tanh 0.36", "tanh pi/9", "tanh 0.2 beta 1.5", "bottom quartic", "bottom power"]
)
def test_residual_of_final_equations(solutions, name):
    sol = solutions[name]
    assert sol.reaches_axis, sol.message
    S = np.linspace(0.05, 0.97, 47)
    # derivatives by differencing the solution itself: checks integration and interpolation
    assert _residual(sol, S, _fd(sol, S, 5e-4)) < 1e-8
    # derivatives from the ODE right-hand side, s_xx' from eq. (constit): checks the
    # reformulation in (sigma, w, v), down to the axis
    Sa = np.concatenate([np.geomspace(1e-3, 0.05, 12), S])
    assert _residual(sol, Sa, np.array(sol.derivatives(Sa))) < 1e-12


@pytest.mark.parametrize(
    "name", ["tanh 0.36", "tanh pi/9", "tanh 0.2 beta 1.5", "bottom quartic", "bottom power"]
)
def test_exact_integral_identities(solutions, name):
    """int_0^1 S^k (eqs. final) dS, by parts with s_xz(0) = 0 and s(1) = 0:

    k = 0:  2 int s_zz = 1,              2 int s_xz = t s_xx(0)
    k >= 1: (k+2) int S^k s_zz - t k int S^(k-1) s_xz = 1/(k+1)
            (k+2) int S^k s_xz - t k int S^(k-1) s_xx = 0
    """
    sol = solutions[name]
    m, t = sol.moments, sol.t
    assert abs(m["s_zz"][0] - 0.5) < 1e-10
    assert abs(m["s_xz"][0] - 0.5 * t * sol.axis["s_xx"]) < 1e-10
    for k in (1, 2):
        assert abs((k + 2) * m["s_zz"][k] - t * k * m["s_xz"][k - 1] - 1 / (k + 1)) < 1e-10
        assert abs((k + 2) * m["s_xz"][k] - t * k * m["s_xx"][k - 1]) < 1e-10


def test_identities_by_quadrature_of_the_dense_solution(solutions):
    """The same identities with the integrals taken over sol.at (not the ODE's quadratures)."""
    sol = solutions["tanh 0.36"]
    x, w = np.polynomial.legendre.leggauss(60)
    edges = np.linspace(0.0, 1.0, 9)
    I_zz = I_xz = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        S = 0.5 * (b - a) * x + 0.5 * (a + b)
        _, sxz, szz = sol.at(S)
        I_zz += 0.5 * (b - a) * w @ szz
        I_xz += 0.5 * (b - a) * w @ sxz
    assert abs(I_zz - 0.5) < 1e-10
    assert abs(I_xz - 0.5 * sol.t * sol.at(0.0)[0]) < 1e-10


def test_axis_values_converge_with_tolerance():
    psi = th.TanhPsi(PHI, 3.0)
    a = th.solve_from_surface(PHI, psi).axis
    b = th.solve_from_surface(PHI, psi, rtol=1e-10, atol=1e-13).axis
    for k in ("s_xx", "s_zz", "ds_xz"):
        assert abs(a[k] - b[k]) < 1e-9
    # at S = 0 the constitutive limit s_xx = s_zz - s_xz'(0)/alpha holds
    assert abs(a["s_xx"] - (a["s_zz"] - a["ds_xz"] / psi.slope0)) < 1e-14


def test_A_D_B_match_the_derivation():
    psi = th.TanhPsi(PHI, 3.0)
    for S in (0.05, 0.3, 0.8, 1.0):
        m = th.matrices(PHI, psi, S)
        c = 1 / math.tan(2 * float(psi(S)))
        d11 = 1 + 4 * T * float(psi.d(S)) / math.sin(2 * float(psi(S))) ** 2
        assert np.allclose(m["A"], [[-(2 * T * c + S), T], [T, -S]], rtol=1e-14)
        assert np.allclose(m["D"], [[d11, 0], [0, 1]], rtol=1e-14)
        # B from the regularised pieces (e, h) equals A^-1 D
        assert np.allclose(th.B_matrix(PHI, psi, S), m["B"], rtol=1e-11, atol=1e-12)
        assert math.isclose(m["detA"], S * (2 * T * c + S) - T * T, rel_tol=1e-12)


def test_propagator_agrees_with_inward_integration(solutions):
    for name in ("tanh 0.36", "tanh pi/9", "bottom quartic"):
        sol = solutions[name]
        prop = th.propagator(sol.phi, sol.psi)
        assert abs(prop.s()[1] - sol.axis["s_zz"]) < 1e-9, name
        assert abs(prop.M - sol.M) < 1e-9
        for i in (len(prop.S) // 4, len(prop.S) // 2, 3 * len(prop.S) // 4):
            sxz, szz = prop.s(i)
            _, sxz_o, szz_o = sol.at(prop.S[i])
            assert abs(sxz - sxz_o) < 1e-9 and abs(szz - szz_o) < 1e-9


def test_naive_exponential_is_wrong_because_B_does_not_commute(solutions):
    sol = solutions["tanh pi/9"]
    psi, phi = sol.psi, sol.phi
    comm = th.B_commutator(phi, psi, 0.3, 0.7)
    assert np.max(np.abs(comm)) > 0.1
    # where the integral exists the naive exponential differs from the solution ...
    naive = th.naive_exponential(phi, psi, 0.5)
    assert abs(naive["s_zz"] - sol.at(0.5)[2]) > 1e-3
    # ... and towards the axis it runs away (int B diverges there), the solution does not
    far = th.naive_exponential(phi, psi, 0.01)
    assert abs(far["s_zz"] - sol.at(0.01)[2]) > 1.0
    assert abs(sol.at(0.01)[2] - sol.axis["s_zz"]) < 1e-3


def test_det_A_zero_stops_the_solution_and_says_so():
    phi = 0.7  # alpha t > 1: det A(0) < 0 < det A(1)
    psi = th.TanhPsi(phi, 3.0)
    pts = th.singular_points(phi, psi)
    assert len(pts) == 1 and pts[0].kind == "det A = 0"
    assert abs(th.det_A(phi, psi, pts[0].S)) < 1e-10
    sol = th.solve_from_surface(phi, psi)
    assert not sol.reaches_axis and sol.axis is None and sol.M is None and sol.moments is None
    assert "det A = 0" in sol.message
    assert math.isnan(sol.at(0.5 * pts[0].S)[2]) and math.isnan(sol.at(0.0)[0])
    assert np.isfinite(sol.at(0.5 + 0.5 * pts[0].S)[2])
    # the local exponent: B ~ B0/(S - S*), s ~ |S - S*|^mu with mu = -tr B0 (> 0 here: the
    # solution from the surface stays finite at S*, its continuation below is not unique)
    Ss, d = pts[0].S, 1e-7
    B0 = d * th.B_matrix(phi, psi, Ss + d)
    assert pts[0].exponent == pytest.approx(-np.trace(B0), rel=1e-4) and pts[0].exponent > 0
    assert abs(np.linalg.det(B0)) < 1e-4 * np.max(np.abs(B0)) ** 2  # rank one
    near = np.array(sol.at(Ss + 1e-4))
    assert np.all(np.isfinite(near)) and np.max(np.abs(near)) < 1.0
    # no false alarms where the axis is reached
    assert th.singular_points(PHI, th.TanhPsi(PHI, 3.0)) == []


def test_sin2psi_zero_is_a_singular_point():
    psi = th.SeriesPsi(1.64052, 2.77268, 3.872)  # the paper's centre fit: Psi(1) = 2.74
    phi = math.pi / 9
    pts = [p for p in th.singular_points(phi, psi) if p.kind == "sin(2 Psi) = 0"]
    assert pts and abs(float(psi(pts[-1].S)) - math.pi / 2) < 1e-12
    sol = th.solve_from_surface(phi, psi)
    assert not sol.reaches_axis and "sin(2 Psi) = 0" in sol.message


@pytest.mark.parametrize("psi1", [None, 0.7, 0.5])
def test_surface_slopes_match_the_linear_surface_solution(psi1):
    psi = th.TanhPsi(PHI, 3.0, psi1=psi1)
    sol = th.solve_from_surface(PHI, psi)
    p1 = float(psi(1.0))
    c1 = 1 / math.tan(2 * p1)
    delta = 1 + 2 * T * c1 - T * T  # by hand: s = (1 - S)(r, p, q), see surface_slopes
    expect = {"s_xx": -1 / delta, "s_xz": -T / delta, "s_zz": -(1 + 2 * T * c1) / delta}
    assert th.surface_slopes(PHI, psi) == pytest.approx(expect, rel=1e-14)
    # one-sided differences of the solution at the surface (s(1) = 0)
    h = 1e-5
    got = [(-3 * 0.0 + 4 * a - b) / (-2 * h) for a, b in zip(sol.at(1 - h), sol.at(1 - 2 * h))]
    for name, g in zip(("s_xx", "s_xz", "s_zz"), got):
        assert abs(g - expect[name]) < 1e-6
    # Y at the surface: 1/|sin(2 Psi(1) + phi)|, computed from the solution just inside
    y2_sol = sol.Y2(1 - 1e-7)
    assert abs(y2_sol - 1 / math.sin(2 * p1 + PHI) ** 2) < 1e-5
    assert th.Y2_surface(PHI, p1) >= 1.0
    if psi1 is None:
        assert abs(th.Y2_surface(PHI, p1) - 1.0) < 1e-14  # marginal only at eq. (psi1)
    else:
        assert th.Y2_surface(PHI, p1) > 1.0 + 1e-3  # any other Psi(1): unstable surface


def test_unstable_interval_at_small_angle():
    sol = th.solve_from_surface(0.1, th.TanhPsi(0.1, 3.0))
    (a, b), *rest = sol.unstable_intervals()
    assert rest == [] and a == 0.0 and 0.3 < b < 0.45
    assert abs(sol.Y2(b) - 1.0) < 1e-9 and sol.Y2(0.0) > 1.5
    stable = th.solve_from_surface(PHI, th.TanhPsi(PHI, 3.0))
    assert stable.unstable_intervals() == [] and stable.Y2_extremes()["min"] < 0.5


def _phi0_limits(S, beta):
    """The phi -> 0 expansion derived by hand (docs/theory.md): with Psi0 = (pi/4) tanh(beta
    S)/tanh(beta), s_zz = (1 + t^2)(1 - S) + O(t^3), s_xx = 1 - S + t x1 + O(t^2),
    s_xz = t (1 - S) + t^2 u2 + O(t^3), x1 = -2 cot(2 Psi0)(1 - S), u2/S = -int_S^1 x1'/s^2."""

    def x1(s):
        return -2 * (1 - s) / math.tan(2 * (math.pi / 4) * math.tanh(beta * s) / math.tanh(beta))

    def u2(s):
        dx1 = lambda q, h=1e-6: (x1(q + h) - x1(q - h)) / (2 * h)  # noqa: E731
        return -s * quad(lambda q: dx1(q) / q**2, s, 1, epsabs=1e-13)[0]

    return np.array([x1(s) for s in S]), np.array([u2(s) for s in S])


def test_small_angle_limit():
    S = np.array([0.3, 0.5, 0.7, 0.9])
    x1, u2 = _phi0_limits(S, 3.0)
    errs = []
    for phi in (0.01, 0.005):
        t = math.tan(phi)
        sxx, sxz, szz = th.solve_from_surface(phi, th.TanhPsi(phi, 3.0)).at(S)
        e_zz = np.max(np.abs(szz - (1 + t * t) * (1 - S))) / t**3
        e_xx = np.max(np.abs((sxx - (1 - S)) / t - x1)) / t
        e_xz = np.max(np.abs((sxz / t - (1 - S)) / t - u2)) / t
        errs.append((e_zz, e_xx, e_xz))
    # the remainders scale as derived: bounded and nearly the same at t and t/2
    for a, b in zip(*errs):
        assert a < 5 and abs(a / b - 1) < 0.1
    # the surface slopes go to the lithostatic ones, the axis to s_zz(0) -> 1
    sl = th.surface_slopes(1e-4, th.TanhPsi(1e-4, 3.0))
    assert sl["s_zz"] == pytest.approx(-1.0, abs=1e-7) and sl["s_xx"] == pytest.approx(-1, abs=1e-7)
    assert th.solve_from_surface(0.005, th.TanhPsi(0.005, 3.0)).axis["s_zz"] > 0.999


def test_bad_inputs_raise():
    psi = th.TanhPsi(PHI, 3.0)
    for bad in (0.0, -0.1, math.pi / 4, 1.0, math.nan):
        with pytest.raises(ValueError, match=r"phi=.*\(0, pi/4\)"):
            th.solve_from_surface(bad, psi)
    with pytest.raises(ValueError, match="beta"):
        th.TanhPsi(PHI, 0.0)
    with pytest.raises(ValueError, match="beta"):
        th.TanhPsi(PHI, -3.0)
    nanpsi = th.CustomPsi(
        lambda s: np.where(s > 0.5, np.nan, 0.5 * s), lambda s: 0.5 + 0 * s, check=False
    )
    with pytest.raises(ValueError, match="not finite"):
        th.solve_from_surface(PHI, nanpsi)
    with pytest.raises(ValueError, match="psi"):
        th.solve_from_surface(PHI, lambda s: s)
    sol = th.solve_from_surface(PHI, psi)
    with pytest.raises(ValueError, match=r"S=.*\[0, 1\]"):
        sol.at(1.5)
