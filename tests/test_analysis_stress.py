"""Contact stress on plaquettes: hand-computed cases, the conservation law, invariants,
ensemble averaging, scaled stresses and the Psi(S) fits."""

import dataclasses

import numpy as np
import pytest

from taichipile import analysis as an
from taichipile.analysis import synthetic as syn

MG = 0.001  # m g of the synthetic piles (m = 1, g = 0.001)


def cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def torques(pile):
    """Torque on each grain: contact forces at the contact point, floor forces at (x_i, 0)."""
    t = np.zeros(pile.n)
    c = pile.contacts
    d = pile.x[c.j] - pile.x[c.i]
    nhat = d / np.linalg.norm(d, axis=1)[:, None]
    arm_i = (pile.radius[c.i] - c.overlap / 2)[:, None] * nhat
    arm_j = arm_i - d
    np.add.at(t, c.i, cross(arm_i, c.force))
    np.add.at(t, c.j, cross(arm_j, -c.force))
    fl = pile.floor
    arm = np.column_stack([np.zeros(len(fl)), -pile.x[fl.i, 1]])
    np.add.at(t, fl.i, cross(arm, fl.force))
    return t


def test_stack3_is_a_static_state(stack):
    assert np.abs(stack.net_forces()).max() < 1e-18
    assert np.abs(torques(stack)).max() < 1e-18
    c = stack.contacts
    n = (stack.x[c.j] - stack.x[c.i]) / 2.0
    fn = -np.sum(c.force * n, axis=1)  # compressive normal force on i
    ft = np.abs(cross(n, c.force))
    np.testing.assert_allclose(fn, MG / 2)
    np.testing.assert_allclose(ft, MG / 6)
    assert np.all(ft <= stack.params.model.mu * fn)
    np.testing.assert_allclose(stack.floor.force, MG * np.array([[1 / 6, 1.5], [-1 / 6, 1.5]]))


def test_stack3_stress_in_one_plaquette(stack):
    # sum of F (x) l over the two contacts and the two floor contacts, by hand:
    # contacts: [[0.2, +-4/15], [+-0.6, 0.8]] m g; floors: [[0, +-1/6], [0, 1.5]] m g
    sigma = an.plaquette_stress(stack, an.Grid(side=10.0, nx=0, ny=1))[0, 0]
    np.testing.assert_allclose(sigma, MG * np.array([[0.4, 0.0], [0.0, 4.6]]) / 100, atol=1e-18)


def test_stack3_stress_shared_by_branch_length(stack):
    # side 2: columns [-3,-1), [-1,1), [1,3); rows [0,2), [2,4).
    # Branch from the top (0, 2.6) to (-1.2, 1): crosses y = 2 at s = 3/8 and x = -1 at
    # s = 5/6, so 3/8 of it lies in (row 1, col 1), 11/24 in (0, 1) and 1/6 in (0, 0).
    grid = an.Grid(side=2.0, nx=1, ny=2)
    s = an.plaquette_stress(stack, grid) * 4 / MG  # sum of fractions * dyad, in m g
    dl = np.array([[0.2, 4 / 15], [0.6, 0.8]])  # contact (0, 2)
    dr = np.array([[0.2, -4 / 15], [-0.6, 0.8]])  # contact (1, 2)
    fl = np.array([[0.0, 1 / 6], [0.0, 1.5]])
    fr = np.array([[0.0, -1 / 6], [0.0, 1.5]])
    expect = np.zeros((2, 3, 2, 2))
    expect[1, 1] = 3 / 8 * (dl + dr)
    expect[0, 1] = 11 / 24 * (dl + dr)
    expect[0, 0] = fl + dl / 6
    expect[0, 2] = fr + dr / 6
    np.testing.assert_allclose(s, expect, atol=1e-12)
    # the same in the paper's frame: s_xz = -S_xy, odd in x
    sxx, sxz, szx, szz = an.stress.to_paper_frame(s)
    assert sxz[0, 2] == pytest.approx(-sxz[0, 0]) and sxz[0, 2] > 0


def test_lattice_under_uniform_load(lattice):
    load_g = 10.0 * 0.001
    sigma = an.plaquette_stress(lattice)  # 5 columns x 8 rows
    lowest_top = min(lattice.x[lattice.mass > 0, 1])
    rows = an.Grid.covering(lattice).y_edges[1:] <= lowest_top
    inner = sigma[rows][:, 1:-1]  # the outer columns hold one grain column, not two
    assert inner.shape[:2] == (6, 3)
    np.testing.assert_allclose(inner[..., 1, 1], load_g / 1.2, rtol=1e-12)
    np.testing.assert_allclose(inner[..., 0, 0], 0, atol=1e-15)
    np.testing.assert_allclose(inner[..., 0, 1], 0, atol=1e-15)
    f = an.stress_field(lattice, apex="top", phi=0.4, density="grain")
    np.testing.assert_allclose(f.psi[rows][:, 1:-1], 0, atol=1e-12)
    np.testing.assert_allclose(f.P[rows][:, 1:-1], load_g / 2.4, rtol=1e-12)


def test_grain_pressure_of_the_lattice(lattice):
    _, P = an.grain_stress(lattice)
    mid = (lattice.mass == 0) & ~lattice.fixed
    a = 0.68 - 0.01 / 2  # centre to contact point
    np.testing.assert_allclose(P[mid], 10 * 0.001 * a / (np.pi * 0.68**2), rtol=1e-9)


@pytest.mark.parametrize("which", ["stack", "lattice", "ensemble"])
def test_load_across_horizontal_lines_is_the_weight_above(which, request):
    piles = request.getfixturevalue(which)
    for pile in piles if isinstance(piles, list) else [piles]:
        top = float(pile.x[:, 1].max())
        for y in np.linspace(0.05, top - 0.05, 23):
            f = an.load_across(pile, y)
            w = an.weight_above(pile, y)
            assert f[1] == pytest.approx(w, rel=1e-10, abs=1e-15)
            assert abs(f[0]) < 1e-12 * max(w, 1e-3)
        carried, weight = an.row_balance(pile)
        np.testing.assert_allclose(carried, weight, rtol=1e-10, atol=1e-16)


def test_segments_outside_the_grid_are_an_error(ensemble):
    with pytest.raises(ValueError, match="outside the grid"):
        an.plaquette_stress(ensemble[0], an.Grid(side=2.4, nx=1, ny=1))


def test_invariants_of_known_tensors():
    rng = np.random.default_rng(3)
    P = rng.uniform(1, 2, 50)
    R = rng.uniform(0.1, 0.9, 50) * P
    psi = rng.uniform(-1.5, 1.5, 50)
    sxx, szz, sxz = P - R * np.cos(2 * psi), P + R * np.cos(2 * psi), R * np.sin(2 * psi)
    P2, R2, psi2, Y = an.invariants(sxx, sxz, szz, phi=0.4)
    np.testing.assert_allclose([P2, R2, psi2], [P, R, psi], rtol=1e-12)
    np.testing.assert_allclose(Y, R / (P * np.sin(0.4)))
    # uniaxial compression f e e along e at angle t from z towards +x: Psi = t, P = R = f/2
    t = 0.3
    e = np.array([np.sin(t), np.cos(t)])  # (x, z) components
    s = 2.0 * np.outer(e, e)
    P3, R3, psi3 = an.invariants(s[0, 0], s[0, 1], s[1, 1])
    assert (P3, R3, psi3) == pytest.approx((1.0, 1.0, t))


def test_psi_frame_a_contact_leaning_outwards():
    # two grains touching along a branch that goes down and to the right at 45 degrees:
    # the contact pushes along the branch, so the major axis is at +pi/4 from z (down).
    x = np.array([[0.0, 3.0], [np.sqrt(2.0), 3.0 - np.sqrt(2.0)]])
    n = (x[1] - x[0]) / 2.0
    pile = syn.make_pile(x, 1.01, 1.0, syn._contacts(x, np.full(2, 1.01), [(0, 1)], [-MG * n]), n=2)
    f = an.stress_field(pile, 10.0, apex=5.0, phi=0.4, density="grain")
    k = np.nonzero(np.isfinite(f.psi))
    assert np.allclose(f.psi[k], np.pi / 4)


def test_ensemble_mean_is_stress_first(ensemble):
    f = an.stress_field(ensemble)
    per = [np.stack(an.stress.to_paper_frame(an.plaquette_stress(p, f.grid)), -1) for p in ensemble]
    mean = np.mean(per, axis=0)
    np.testing.assert_allclose(f.sxx, mean[..., 0])
    np.testing.assert_allclose(f.sxz, 0.5 * (mean[..., 1] + mean[..., 2]))
    P, R, psi, Y = an.invariants(mean[..., 0], f.sxz, mean[..., 3], f.phi)
    np.testing.assert_allclose(f.psi, psi, equal_nan=True)
    np.testing.assert_allclose(f.Y, Y, equal_nan=True)
    # jackknife of a linear quantity is the standard error of the mean
    np.testing.assert_allclose(
        f.szz_err, np.std([q[..., 3] for q in per], axis=0, ddof=1) / 2, atol=1e-15
    )
    assert f.n_piles == 4
    assert np.isnan(an.stress_field(ensemble[0]).psi_err).all()


def test_frame_and_scaled_stress(ensemble):
    f = an.stress_field(ensemble)
    fits = [an.fit_triangle(p.x, p.radius) for p in ensemble]
    H = np.mean([q.apex_height for q in fits])
    assert f.apex_height == pytest.approx(H)
    np.testing.assert_allclose(f.z, H - f.grid.y_centres)
    np.testing.assert_allclose(f.x, 2.4 * np.arange(-f.grid.nx, f.grid.nx + 1))
    rho = np.mean([p.mass.sum() / q.area for p, q in zip(ensemble, fits)])
    assert f.density == pytest.approx(rho)
    szz, _ = f.scaled("zz")
    rows = f.z > 0
    np.testing.assert_allclose(szz[rows], f.szz[rows] / (rho * 0.001 * f.z[rows, None]))
    S = f.S
    assert S[rows][:, f.grid.nx] == pytest.approx(0)
    g = an.stress_field(ensemble, density="grain")
    assert g.density == pytest.approx(1 / 1.02**2)


def test_folded_field_is_mirror_symmetric(ensemble):
    f = an.stress_field(ensemble).folded()
    ok = np.isfinite(f.psi)
    odd = (f.psi + f.psi[:, ::-1] + np.pi / 2) % np.pi - np.pi / 2  # axes: modulo pi
    np.testing.assert_allclose(odd[ok], 0, atol=1e-12)
    np.testing.assert_allclose(f.szz, f.szz[:, ::-1])


def test_small_configuration_needs_an_explicit_apex(stack):
    with pytest.raises(ValueError, match="apex='top'"):
        an.stress_field(stack)
    f = an.stress_field(stack, apex="top", phi=0.4, density="grain")
    assert f.apex_height == pytest.approx(3.61)


def test_tanh_fit_recovers_beta():
    phi = 0.36
    S = np.linspace(0.05, 1, 20)
    psi = an.TanhFit(3.0, 0, phi, 0, 0)(S)
    fit = an.fit_psi_tanh((S, psi, np.full_like(S, np.nan)), phi=phi)
    assert fit.beta == pytest.approx(3.0, rel=1e-6)
    rng = np.random.default_rng(0)
    noisy = psi + rng.normal(scale=0.01, size=S.shape)
    fit = an.fit_psi_tanh((S, noisy, np.full_like(S, 0.01)), phi=phi)
    assert abs(fit.beta - 3.0) < 3 * fit.err and fit.err < 0.5
    with pytest.raises(ValueError):
        an.fit_psi_tanh((S[:1], psi[:1], S[:1]), phi=phi)


def test_series_fit_recovers_coefficients():
    a, b, c = 1.64052, 2.77268, 3.872
    S = np.linspace(0.02, 0.6, 25)
    psi = a * S - b * S**3 + c * S**5
    fit = an.fit_psi_series((S, psi, np.full_like(S, np.nan)))
    assert (fit.alpha, fit.beta, fit.gamma) == pytest.approx((a, b, c), rel=1e-8)
    rng = np.random.default_rng(1)
    e = np.full_like(S, 0.002)
    fit = an.fit_psi_series((S, psi + rng.normal(scale=0.002, size=S.shape), e))
    for v, err, true in ((fit.alpha, fit.alpha_err, a), (fit.beta, fit.beta_err, b)):
        assert abs(v - true) < 4 * err
    with pytest.raises(ValueError, match="at least 4"):
        an.fit_psi_series((S[:3], psi[:3], e[:3]))


def _curves(values, z):
    """Psi curves on mirror-symmetric columns x = 2.4 k, with S = x tan / z."""
    x = 2.4 * np.arange(-20, 21)
    S = x[None, :] * 0.4 / np.asarray(z)[:, None]
    v = values(S, np.asarray(z)[:, None])
    return an.Curves("psi", np.asarray(z), np.arange(len(z)), S, v, np.full(v.shape, 0.01), 1)


def test_collapse_measure():
    z = [6.0, 9.0, 14.0]
    same = an.collapse(_curves(lambda S, z: 0.5 * S, z))
    assert same.rms == pytest.approx(0, abs=1e-12) and same.chi2_dof == pytest.approx(0)
    shifted = an.collapse(_curves(lambda S, z: (0.5 + 0.01 * z) * S, z))
    # at each s the slopes differ by 0.01 z: spread(s) = std(0.06, 0.09, 0.14) s
    sd = np.std([0.06, 0.09, 0.14], ddof=1)
    np.testing.assert_allclose(shifted.spread, sd * shifted.s, rtol=1e-9)
    assert shifted.rms == pytest.approx(sd * np.sqrt(np.mean(shifted.s**2)), rel=1e-9)
    assert shifted.chi2_dof > 10
    with pytest.raises(ValueError):
        an.collapse(_curves(lambda S, z: S, [6.0]))


def test_psi_maximum_of_a_known_profile(ensemble):
    f = an.stress_field(ensemble).folded()
    S = f.S
    bump = 0.5 - (S - 0.7) ** 2
    g = dataclasses.replace(f, psi=np.where(S >= 0, bump, -bump), coverage=np.ones_like(S))
    m = an.psi_maximum(g, row=0)
    assert m.S_m == pytest.approx(0.7, abs=1e-9) and m.psi_max == pytest.approx(0.5)
    # its error from the points' error bars: a Monte Carlo of the same three points agrees
    e = np.full_like(S, 0.0005)  # small enough for first-order propagation
    g = dataclasses.replace(g, psi_err=e)
    m = an.psi_maximum(g, row=0)
    c = g.grid.nx
    Sr, vr = g.S[0, c:], g.psi[0, c:]
    k = int(np.nanargmax(np.where(Sr > 0, vr, np.nan)))
    rng = np.random.default_rng(1)
    draws = vr[k - 1 : k + 2] + rng.normal(scale=0.0005, size=(4000, 3))
    shift = 0.5 * (draws[:, 0] - draws[:, 2]) / (draws[:, 0] - 2 * draws[:, 1] + draws[:, 2])
    dS = float(np.median(np.diff(Sr[Sr > 0])))
    assert m.err == pytest.approx(np.std(shift * dS), rel=0.15)
    assert m.resolution == pytest.approx(0.5 * dS)


def test_psi_curves_and_fits_run_on_an_ensemble(ensemble):
    f = an.stress_field(ensemble)
    c = an.psi_curves(f)
    assert c.S.shape == (len(c.z), f.grid.ncol) and np.all(np.diff(c.z) > 0)
    assert np.isfinite(an.collapse(c).rms)
    fit = an.fit_psi_series(f, s_max=0.6)
    assert np.isfinite([fit.alpha, fit.alpha_err]).all()
    s = an.scaled_curves(f, "xz", heights=[f.z[0]])
    assert s.row[0] == 0


def test_bulk_and_bottom_rows_apart():
    """Fits of the bulk leave the floor row out; the bottom function is that row alone."""
    from taichipile.analysis.stress import Curves

    S = np.tile(np.linspace(0, 1, 5), (3, 1))
    value = np.array([[0.2] * 5, [0.8] * 5, [0.7] * 5])  # row 0 (floor) at 0.2
    c = Curves("psi", np.array([9.0, 6.0, 3.0]), np.array([0, 1, 2]), S, value, 0 * S + 0.01, 4)
    bulk, bottom = c.bulk(1), c.bottom(1)
    assert bulk.row.tolist() == [1, 2] and bottom.row.tolist() == [0]
    assert np.all(bulk.points()[1] >= 0.7) and np.all(bottom.points()[1] == 0.2)
    assert len(bulk.points()[0]) + len(bottom.points()[0]) == len(c.points()[0])


def test_stability_reads_y_inside_and_at_the_surface(ensemble):
    """Y = 0.6 inside and 1 near the surface by construction: the reading returns them."""
    f = an.stress_field(ensemble)
    S = np.abs(f.S)
    Y = np.where(S > 0.8, 1.0, 0.6)
    g = dataclasses.replace(f, Y=Y, Y_err=np.full_like(Y, 0.01), coverage=np.ones_like(Y))
    st = an.stability(g)
    assert st.median == pytest.approx(0.6) and st.fraction_above == 0.0
    assert st.significant_above == 0.0 and st.surface == pytest.approx(1.0)
    g = dataclasses.replace(g, Y=np.where(S > 0.8, 1.0, 1.5))  # unstable inside
    assert an.stability(g).significant_above > 0.5
    assert an.stability(g, bottom_rows=0).n_plaquettes > an.stability(g).n_plaquettes
