"""A synthetic campaign with known answers for the figures and report tests (no engine).

Piles are lattice triangles (``triangle_grow``: grow()'s recording contract, complete
recordings only) so that every analysis runs on them; ``designed_measures`` then replaces
the numbers the report extracts with values built from known laws, with seeded noise:

* tan(phi) = C1 mu / (1 + C2 mu) * (N / 100)^-X;
* the folded base pressure has a dip of depth ``dip_depth(mu, N, mu_f)`` at the axis;
* W = A L^alpha(mu) over the growth states.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from ensemble_fakes import synthetic_pile

from taichipile import recording as rec
from taichipile.analysis.basepressure import window_dip
from taichipile.analysis.synthetic import lattice_triangle
from taichipile.ensemble import Campaign
from taichipile.ensemble.index import Index
from taichipile.ensemble.measures import pile_measures

C1, C2, X = 2.0, 4.0, 0.1
NOISE = 0.02


def alpha_of(mu: float) -> float:
    return 0.5 - 0.1 * mu


def dip_depth(mu: float, n: int, mu_f: float) -> float:
    """0 at mu <= 0.1 below N = 160, 0.15 (times mu_f/2) otherwise."""
    if mu <= 0.1 and n < 160:
        return 0.0
    return 0.15 * mu_f / 2.0


def _sites(n: int, slope: float = 0.4, rng=None) -> np.ndarray:
    rows = 3
    while True:
        pts = lattice_triangle(rows, slope, radius=1.02, spacing=2.2)
        if len(pts) >= n:
            break
        rows += 1
    order = np.lexsort((np.abs(pts[:, 0]), pts[:, 1]))
    pts = pts[order[:n]] + [0.0, 0.4]
    if rng is not None:  # a different pile per seed
        pts = pts + rng.normal(scale=0.05, size=pts.shape)
    return pts


def triangle_grow(params, *, recording=None, resume=False, callback=None, arch="cpu", **_):
    gp = params.growth
    n = gp.n
    rng = np.random.default_rng(gp.seed)
    frames = [_sites(k, rng=rng) for k in range(gp.snapshot_every, n + 1, gp.snapshot_every)]
    if not frames or len(frames[-1]) != n:
        frames.append(_sites(n, rng=rng))
    xs = frames[-1]
    pile = synthetic_pile(params, xs, frames)
    if recording is not None:
        rec.write_recording(
            recording, pile, frames, rng_state=rng.bit_generator.state, complete=True
        )
        pile.source = Path(recording)
    return pile


triangle_grow.uses_engine = False


def designed_measures(pile):
    m = pile_measures(pile)
    p = pile.params
    mu, n, seed, mu_f = p.model.mu, p.growth.n, p.growth.seed, p.model.mu_f
    rng = np.random.default_rng([seed, int(mu * 1000), n, int(mu_f * 100)])
    tan = C1 * mu / (1 + C2 * mu) * (n / 100) ** (-X) * (1 + NOISE * rng.normal())
    m["tan_phi"] = float(tan)
    m["phi"] = float(math.atan(tan))
    xf = m["grid/base_x_folded"]
    x_max = float(m["x_max"])
    shape = np.clip(1 - (xf / x_max) ** 2, 0, None) * 1.5
    dip = dip_depth(mu, n, mu_f) * np.exp(-((xf / (0.2 * x_max)) ** 2))
    prof = np.where(xf <= x_max, shape - dip + 0.01 * rng.normal(size=len(xf)), 0.0)
    m["base_pressure_folded"] = prof
    m["base_pressure"] = np.concatenate([prof[:0:-1], prof])
    m["dip_window"] = window_dip(xf, prof, x_max)  # the pile's dip, from its profile
    L = 3.0 * np.sqrt(m["grid/roughness_n"])
    m["roughness_L"] = L
    m["roughness_W"] = 0.3 * L ** alpha_of(mu) * (1 + NOISE * rng.normal(size=len(L)))
    return m


designed_measures.covariant = ("stress", "stress_folded")

CAMPAIGN = {
    "name": "figures-synthetic",
    "seeds": 4,
    "base": {"snapshot_every": 20},
    "grid": [
        {"mu": [0.05, 0.1, 0.3, 1.0], "n": [40, 80, 160]},
        {"mu": [1.0], "mu_floor": [1.0, 4.0], "n": [160]},
        {"mu": [0.1, 1.0], "n": [80], "floor": ["fixed"]},  # the robustness study
    ],
}


def synthetic_campaign(root: Path) -> Campaign:
    """Grow CAMPAIGN with triangle_grow in this process and aggregate it with the designed
    measures into root/summary.h5."""
    from taichipile import ensemble as ens

    camp = Campaign.from_dict(CAMPAIGN)
    idx = Index.open(root, camp)
    idx.save()
    for t in camp.tasks():
        path = root / t.recording
        path.parent.mkdir(parents=True, exist_ok=True)
        triangle_grow(t.params, recording=path)
    rep = ens.aggregate(root, measures=designed_measures, measures_id="figures-test")
    assert not rep.skipped, rep.skipped
    return camp
