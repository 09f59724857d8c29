"""figures.quantities.closures and .bottom_closure on a campaign Data whose measurements are
known closures with Gaussian noise of the stated error bars: an OSL pile (eta = 1.8) in the
bulk, a quartic bottom model on the floor row. The OSL fit must find its eta and pass, FPA
(no free parameter) must be rejected, on Psi(S), on the base pressure and on s_xx at the
axis; with a base pressure made by the bottom model, its fit must pass there and predict the
dip; a mu without bulk points says why; every figure is drawn."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from taichipile import analysis as an
from taichipile import theory as th
from taichipile.analysis.basepressure import window_dip
from taichipile.figures import extract as ex
from taichipile.figures.quantities import bottom_closure as bq
from taichipile.figures.quantities import closures as q
from taichipile.theory import classic

PHI, ETA, PILES = 0.4, 1.8, 8
H, SIDE = 40.0, 2.4
PSI_ERR, S_ERR, P_ERR = 0.04, 0.02, 0.03


BOTTOM = th.BottomPsi(PHI, 0.6, psi_max=0.3)
DIP_ERR = 0.05


class FakeSummary:
    """What the quantity modules read from a point's summary (the dip: DIP_ERR over piles)."""

    def __init__(self, name: str, x_max: float, base: dict[str, np.ndarray]) -> None:
        self.name, self.n_piles, self._base = name, PILES, base
        depth = window_dip(base["x"], base["p"], x_max)
        self._means = {"x_max": x_max, "dip_window": depth}

    def mean(self, name: str) -> float:
        return self._means[name]

    def sem(self, name: str) -> float:
        assert name == "dip_window"
        return DIP_ERR

    def count(self, name: str) -> int:
        return PILES

    def base_pressure(self, folded: bool = False, method: str = "footprint") -> dict:
        assert folded and method == "footprint"
        return self._base


def _field(truth, rng) -> an.StressField:
    t = math.tan(PHI)
    nx, ny = int(H / t / SIDE) + 2, int(H / SIDE)
    grid = an.Grid(SIDE, nx, ny)
    x, y = grid.x_centres, grid.y_centres
    z = H - y
    with np.errstate(divide="ignore", invalid="ignore"):
        S = np.where(z[:, None] > 0, np.abs(x)[None, :] * t / z[:, None], np.inf)
    inside = S <= 1.0
    scale = z[:, None] * np.ones_like(S)  # rho g = 1
    s = [np.zeros(S.shape) for _ in range(3)]
    for k, comp in enumerate(truth.at(np.clip(S[inside], 0, 1))):
        s[k][inside] = comp
    s[1] *= np.sign(x)[None, :]  # s_xz odd in x
    err = S_ERR * scale
    sxx, sxz, szz = (np.where(inside, a * scale + rng.normal(scale=err), np.nan) for a in s)
    P, R, psi, Y = an.invariants(sxx, sxz, szz, PHI)
    const = np.full(S.shape, S_ERR)
    return an.StressField(
        grid=grid, x=x, y=y, z=z, apex_height=H, phi=PHI, tan_phi=t, density=1.0, g=1.0,
        n_piles=PILES, sxx=sxx, sxz=sxz, szz=szz, asym=np.zeros(S.shape), P=P, R=R, psi=psi,
        Y=Y, sxx_err=err, sxz_err=err, szz_err=err, P_err=const, R_err=const, psi_err=const,
        Y_err=const, coverage=inside.astype(float), samples=np.zeros((0, ny, len(x), 4)),
        folded_=True,
    )  # fmt: skip


def _point(mu: float, rng, with_points: bool = True, base_from=None) -> ex.Point:
    truth = classic.osl(PHI, ETA)
    x_max = H / math.tan(PHI)
    xb = 4.0 * np.arange(int(x_max / 4) + 1)
    pb = classic.floor_pressure(base_from or truth, xb / x_max, "magnitude")
    base = {"x": xb, "p": pb + rng.normal(scale=P_ERR, size=xb.shape),
            "err": np.full(xb.shape, P_ERR), "count": np.full(xb.shape, PILES)}  # fmt: skip
    pt = ex.Point(FakeSummary(f"mu{mu}", x_max, base), mu, 1000, 2 * mu, False, "{}")
    S = np.linspace(0.03, 1.0, 60) if with_points else np.zeros(0)
    v = truth.psi(S) + rng.normal(scale=PSI_ERR, size=S.shape)
    Sf = np.linspace(0.03, 0.97, 25)
    floor = (Sf, BOTTOM(Sf) + rng.normal(scale=PSI_ERR, size=Sf.shape), np.full(25, PSI_ERR))
    pt.cache[("psi_analysis", 0.6)] = ex.PsiAnalysis(
        pt, PHI, None, None, {}, None, None, (S, v, np.full(S.shape, PSI_ERR)), {}, floor
    )
    pt.cache[("stress_field", True)] = _field(truth, rng)
    return pt


@pytest.fixture(scope="module")
def data() -> ex.Data:
    rng = np.random.default_rng(3)
    pts = {(1.0, 1000): _point(1.0, rng), (0.01, 1000): _point(0.01, rng, with_points=False)}
    return ex.Data(Path("."), None, "fake", pts, {})  # type: ignore[arg-type]


def _row(rows, start: str):
    (row,) = [r for r in rows if r.label.startswith(start)]
    return row


def test_the_true_closure_passes_and_fpa_is_rejected(data):
    c = q.case(data.largest(1.0))
    osl = c.psi_tests["OSL"]
    assert abs(osl.param - ETA) < 3 * osl.param_err
    assert not osl.rejected and osl.dof == len(c.psi_points[0]) - 1
    assert c.psi_tests["FPA"].rejected and c.psi_tests["FPA"].dof == len(c.psi_points[0])
    assert not c.base_tests["OSL"].rejected and c.base_tests["FPA"].rejected
    assert not c.axis_tests["xx"]["OSL"].rejected and c.axis_tests["xx"]["FPA"].rejected
    rows = q.rows(data)
    for start in ("closures against Psi(S), mu = 1", "closures against the base pressure, mu = 1",
                  "s_xx(0) at the axis, mu = 1"):  # fmt: skip
        verdict = _row(rows, start).verdict
        assert "**rejected**: FPA" in verdict and "not rejected: OSL" in verdict
    axis = _row(rows, "s_xx(0) at the axis, mu = 1")
    assert axis.value == pytest.approx(classic.osl(PHI, ETA).axis["s_xx"], abs=3 * axis.err)


def test_a_mu_without_bulk_points_says_why(data):
    row = _row(q.rows(data), "closures against Psi(S), mu = 0.01")
    assert row.measured == "n/a" and "0 bulk Psi points" in row.source
    assert any("OSL" in p for p in q.discussion(data))


def test_every_figure_is_drawn(data, tmp_path):
    from matplotlib.image import imread

    for name, draw in q.FIGURES.items():
        path = draw(data, tmp_path / f"{name}.png", 60)
        img = imread(path)[..., :3]
        assert img.shape[0] > 150 and float(img.std()) > 0.02, name


def test_the_bottom_model_predicts_a_base_pressure_it_made():
    rng = np.random.default_rng(5)
    made = th.solve_from_surface(PHI, BOTTOM)
    pt = _point(1.0, rng, base_from=made)
    data = ex.Data(Path("."), None, "fake", {(1.0, 1000): pt}, {})  # type: ignore[arg-type]
    c = bq.case(pt)
    assert abs(c.fit.S_m - BOTTOM.S_m) < 3 * c.fit.S_m_err and not c.fit.test.rejected
    assert not c.base_test.rejected and c.base_test.dof == len(q.case(pt).base[0])
    # the predicted dip, read with the measurement's window rule, is the one measured
    assert c.predicted_dips["bottom quartic"] == pytest.approx(c.measured_dip.depth, abs=0.05)
    rows = bq.rows(data)
    assert "consistent: bottom quartic" in _row(rows, "dip predicted by the closures").verdict
    verdict = _row(rows, "base pressure from the bottom closure").verdict
    assert verdict == f"not rejected ({q.UNCALIBRATED})"  # no per-pile fields here


def test_the_bottom_figure_is_drawn(data, tmp_path):
    from matplotlib.image import imread

    path = bq.FIGURES["bottom_closure"](data, tmp_path / "b.png", 60)
    assert float(imread(path)[..., :3].std()) > 0.02
