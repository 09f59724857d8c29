"""The campaigns behind the paper's figures, one per scale.

Each scale is a campaign dict for :meth:`taichipile.ensemble.Campaign.from_dict`: a union
of grids (see docs/ensemble.md). Piles are shared wherever two grids reach the same
parameters with the same seed (the N sweep at N = 500 reuses the mu sweep's piles, the
mu_f study reuses the plain mu = 1 point for mu_f = 2 mu = 2).

* ``quick``: a smoke run that finishes in a few minutes on two cores (CI runs it): N up
  to 240, 4 seeds per point, 5 values of mu, a floor and a solver variant (68 piles).
* ``laptop``: under 2 hours on two cores: N up to 1000, 16 to 48 seeds per point, with the
  robustness studies (floor readings, FIRE against CG) and the floor-row artefact.
* ``paper``: the paper's sizes and counts (718, 1123 and 555 piles at mu = 0.01, 0.1, 1 and
  N = 4000, the mu sweep at N = 3000, the N sweep, mu_f = 1, 2, 4, N = 600 at mu = 0.35);
  meant for a cluster (``--scheduler``).
* ``stress``: the paper's three stress-field ensembles (718, 1123, 555 piles at mu = 0.01,
  0.1, 1) at the N its caption heights give with this model's piles
  (:mod:`.stress_scale`: the inference, the classic protocol pinned, its own seeds).

The figures do not depend on these exact grids: :mod:`.extract` finds the mu sweep, the N
sweeps, the mu_f study and the single piles in whatever summary it is given.

Seeds are disjoint between sizes: the seeds of size N start at ``N * SEED_STRIDE``
(:func:`campaign_dict` splits each grid by N). A pile of N = 500 with seed s is exactly the
first half of the pile of N = 1000 with seed s, so shared seeds would correlate the points
of an N sweep and understate the error of every exponent fitted against N.
"""

from __future__ import annotations

import copy
from typing import Any

from .. import paper
from ..ensemble.campaign import Campaign
from . import stress_scale

SCALES: dict[str, dict[str, Any]] = {
    "quick": {
        "name": "figures-quick",
        "description": "smoke run of every figure: N <= 240, 4 seeds per point",
        "seeds": 4,
        "base": {"snapshot_every": 10},
        "grid": [
            # tan(phi) against mu (Pade), base pressure against mu, Psi maps and lines
            {"mu": [0.01, 0.03, 0.1, 0.35, 1.0], "n": [240]},
            # N sweeps: tan(phi) N^x collapse, base pressure against N, N_c(mu)
            {"mu": [0.01, 0.1, 1.0], "n": [120, 180]},
            # floor friction mu_f = 1, 4 (mu_f = 2 is the plain mu = 1 point)
            {"mu": [1.0], "mu_floor": [1.0, 4.0], "n": [240]},
            # robustness: another floor reading and the other solver (the N sweep's seeds)
            {"mu": [0.1, 1.0], "n": [120], "floor": ["fixed"]},
            {"mu": [0.1, 1.0], "n": [120], "solver": ["cg"]},
        ],
    },
    "laptop": {
        "name": "figures-laptop",
        "description": "laptop run: N <= 1000, 16-48 seeds per point, the floor, solver and "
        "floor-row studies (about 1.5 h on 2 cores)",
        "seeds": 16,
        "base": {"snapshot_every": 25},
        "grid": [
            {"mu": [0.01, 0.03, 0.1, 0.2, 0.35, 0.6, 1.0], "n": [500]},
            {"mu": [0.01, 0.1, 1.0], "n": [1000], "seeds": 20},
            # the dip at mu = 1 is a few tenths of M g/(2 x_max): 48 piles for its error bar
            {"mu": [1.0], "n": [1000], "seeds": 48},
            {"mu": [0.01, 0.1, 1.0], "n": [125, 250, 500]},
            {"mu": [1.0], "mu_floor": [1.0, 4.0], "n": [1000], "seeds": 24},
            {"mu": [0.35], "n": [600], "seeds": 2},
            # issue 10 section 3: the mu sweep under the other floor readings (same seeds as
            # the default's); 'rolling' spreads without end at mu = 0.1 and 0.35 (a pile of
            # 500 takes over 10 min: docs/floor_study), so it is grown at mu = 0.01 and 1
            {"mu": [0.01, 0.1, 0.35, 1.0], "n": [500], "floor": ["fixed"]},
            {"mu": [0.01, 1.0], "n": [500], "floor": ["rolling"]},
            # FIRE against CG, the same seeds relaxed by each
            {"mu": [0.1, 1.0], "n": [200], "solver": ["fire", "cg"]},
            # the floor-row artefact: which grain sits on the axis (docs/figures/artefact)
            {
                "mu": [1.0],
                "n": [500],
                "size_order": ["alternate", "alternate-large", "random"],
                "snapshot_every": [50],
                "seeds": 24,
                "seed_start": 7_500_000,
            },
        ],
    },
    "paper": {
        "name": "figures-paper",
        "description": "the paper's sizes and counts; for a cluster (--scheduler)",
        "seeds": 100,
        "base": {"snapshot_every": 100},
        "grid": [
            # fig. tanphi (upper panel): N = 3000
            {"mu": [0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.7, 1.0], "n": [paper.PADE_N]},
            # the three ensembles of the text, N = 4000 (figs. basep, psidir, psilines, simsol)
            *(
                {"mu": [mu], "n": [paper.BASE_PRESSURE_N], "seeds": count}
                for mu, count in paper.STRESS_ENSEMBLES.items()
            ),
            # N sweeps (figs. tanphi lower panel, basep lower panel, Nc)
            {"mu": [0.01, 0.05, 0.1, 0.2, 0.35, 0.5, 1.0], "n": [250, 500, 1000, 2000, 3000]},
            # fig. muf: mu_f = 1, 4 (mu_f = 2 is the mu = 1, N = 4000 ensemble above)
            {
                "mu": [1.0],
                "mu_floor": [m for m in paper.MU_FLOOR_VALUES if m != 2.0],
                "n": [paper.BASE_PRESSURE_N],
                "seeds": 200,
            },
            # fig. forcechains: N = 600, mu = 0.35
            {"mu": [paper.FORCECHAINS_MU], "n": [paper.FORCECHAINS_N], "seeds": 4},
        ],
    },
    # grids of one N each with their own seed_start (above every other scale's seeds)
    "stress": stress_scale.campaign_dict(),
}


def scale_names() -> tuple[str, ...]:
    return tuple(SCALES)


SEED_STRIDE = 1000  # seeds of size N: N * SEED_STRIDE, N * SEED_STRIDE + 1, ...


def _split_by_n(grid: dict[str, Any]) -> list[dict[str, Any]]:
    """One grid per N, each with its own seed range (see the module docstring); a grid of
    one N that gives its own ``seed_start`` keeps it."""
    if "seed_start" in grid:
        if len(grid["n"]) != 1:
            raise ValueError(f"grid {grid}: seed_start is only kept for a grid of one N")
        return [copy.deepcopy(grid)]
    out = []
    for n in grid["n"]:
        g = copy.deepcopy(grid)
        g["n"] = [n]
        g["seed_start"] = int(n) * SEED_STRIDE
        out.append(g)
    return out


def campaign_dict(scale: str) -> dict[str, Any]:
    """The campaign of a scale as the dict Campaign.from_dict takes (a copy), every grid
    split by N onto disjoint seeds."""
    if scale not in SCALES:
        raise ValueError(f"unknown scale {scale!r}; scales: {', '.join(SCALES)}")
    d = copy.deepcopy(SCALES[scale])
    d["grid"] = [g for grid in d["grid"] for g in _split_by_n(grid)]
    return d


def campaign(scale: str) -> Campaign:
    """The validated campaign of a scale."""
    return Campaign.from_dict(campaign_dict(scale), source=f"scale {scale!r}")


def describe(scale: str) -> list[tuple[str, int, int]]:
    """(grid text, points, piles) per grid, and the campaign's distinct piles, for docs."""
    camp = campaign(scale)
    rows = []
    for g in camp.grids:
        text = ", ".join(f"{k} = {v}" for k, v in g.axes.items())
        npts = 1
        for v in g.axes.values():
            npts *= len(v)
        rows.append((f"{text}; {len(g.seeds)} seeds", npts, npts * len(g.seeds)))
    return rows
