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
  (:func:`stress_campaign_dict`: the classic protocol pinned, its own seeds; the
  inference of N is :mod:`.quantities.stress_ensembles`).

A scale is a list of points and a list of quantities: :data:`SCALES` the points (a
campaign dict; ``paper``'s report follows issue 11's :data:`POINTS`, grown in batches by
:mod:`.paper_scale`) and :data:`QUANTITIES` the modules of :mod:`.quantities` its report
is made of (:mod:`.registry`).

The figures do not depend on these exact grids: :mod:`.extract` finds the mu sweep, the N
sweeps, the mu_f study and the single piles in whatever summary it is given.

Seeds are disjoint between sizes: the seeds of size N start at ``N * SEED_STRIDE``
(:func:`campaign_dict` splits each grid by N). A pile of N = 500 with seed s is exactly the
first half of the pile of N = 1000 with seed s, so shared seeds would correlate the points
of an N sweep and understate the error of every exponent fitted against N.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

from .. import paper
from ..ensemble.campaign import Campaign
from ..params import PROTOCOLS, Params, protocol_name

SEED_STRIDE = 1000  # seeds of size N: N * SEED_STRIDE, N * SEED_STRIDE + 1, ...

# ------------------------------------------------------------------ the stress ensembles
STRESS_PROTOCOL = "classic"  # as the paper-scale points (PAPER_PROTOCOL)
STRESS_CAMPAIGN_NAME = "figures-stress"
#: N of each ensemble: the inference of :mod:`.quantities.stress_ensembles`, rounded to 10
#: (README of docs/figures/stress)
STRESS_N = {0.01: 760, 0.1: 500, 1.0: 430}
#: seeds of the point at N start at STRESS_SEED_BASE + N * STRESS_SEED_STRIDE: above every
#: seed of the other scales (N * SEED_STRIDE + count, N <= 10^5), and room for 10^4 per point
STRESS_SEED_BASE = 10**9
STRESS_SEED_STRIDE = 10**4
#: snapshots every this many grains (the roughness measures need a few growth states)
STRESS_SNAPSHOT_EVERY = 100


def stress_seed_start(n: int) -> int:
    return STRESS_SEED_BASE + int(n) * STRESS_SEED_STRIDE


def stress_campaign_dict(n_by_mu: dict[float, int] | None = None) -> dict[str, Any]:
    """The stress ensembles' campaign as Campaign.from_dict takes it: one grid per mu at
    its N (default :data:`STRESS_N`) with the paper's number of realizations.

    >>> sum(g["seeds"] for g in stress_campaign_dict()["grid"])
    2396
    """
    n_by_mu = dict(STRESS_N if n_by_mu is None else n_by_mu)
    if set(n_by_mu) != set(paper.STRESS_ENSEMBLES):
        raise ValueError(f"n_by_mu: must give N for mu = {sorted(paper.STRESS_ENSEMBLES)}")
    grids = []
    for mu, count in paper.STRESS_ENSEMBLES.items():
        n = int(n_by_mu[mu])
        if not 0 < n < STRESS_SEED_STRIDE:
            raise ValueError(f"n_by_mu[{mu}]={n!r}: must be in 1..{STRESS_SEED_STRIDE - 1}")
        grids.append({"mu": [mu], "n": [n], "seeds": count, "seed_start": stress_seed_start(n)})
    base = {"snapshot_every": STRESS_SNAPSHOT_EVERY, **PROTOCOLS[STRESS_PROTOCOL]}
    return {
        "name": STRESS_CAMPAIGN_NAME,
        "description": "the paper's stress-field ensembles (718, 1123, 555 piles) at the N "
        "of its caption heights",
        "base": base,
        "grid": grids,
    }


# ------------------------------------------------------------------ the paper's points
#: the growth protocol of every paper-scale pile (params.PROTOCOLS; docs/benchmarks.md,
#: "Growth protocols": the seated protocol moves the dip these points measure)
PAPER_PROTOCOL = "classic"
PAPER_CAMPAIGN_NAME = "figures-paper-points"
#: the parameters a point's piles may differ in: how often growth is recorded
SPACINGS = ("snapshot_every", "checkpoint_every")


def is_default_reading(params: Params) -> bool:
    """FIRE on the gripping floor, grains in the paper's size order (small first, then
    alternating), grown under :data:`PAPER_PROTOCOL`: the reading the paper-scale points
    are; a control of a like-for-like campaign (another floor, size order, relaxation or
    protocol) is not.

    >>> is_default_reading(Params.from_kwargs(protocol="classic"))
    True
    >>> is_default_reading(Params.from_kwargs(size_order="alternate-large"))
    False
    """
    from ..analysis.likeforlike import DEFAULT_READING, DEFAULT_SIZE_ORDER, relaxation_of

    return (
        (relaxation_of(params), params.model.floor) == DEFAULT_READING
        and params.growth.size_order == DEFAULT_SIZE_ORDER
        and protocol_name(params.relax) == PAPER_PROTOCOL
    )


@dataclass(frozen=True)
class PaperPoint:
    """One point of the paper scale: its grid (parameter lists of one value each), the
    statistic to watch ('dip' or None: a fixed count), the target error and the pile cap,
    and the batch."""

    name: str
    grid: dict[str, list[Any]]
    statistic: str | None = "dip"
    target_err: float = 0.07
    max_piles: int = 150
    batch: int = 25

    @property
    def n(self) -> int:
        return int(self.grid["n"][0])

    def grid_with(self, seeds: int) -> dict[str, Any]:
        return {**self.grid, "seeds": seeds, "seed_start": self.n * SEED_STRIDE}

    def holds(self, params: Params) -> bool:
        """Whether a pile of ``params`` is one of this point's: the values of its grid
        (mu_floor None unless the grid gives it: the paper's 2 mu) and the default
        reading, :func:`is_default_reading`. The snapshot and checkpoint spacings are not
        compared: they do not change a pile.

        >>> p = POINTS[0]
        >>> p.holds(Params.from_kwargs(mu=1.0, n=4000, seed=7, snapshot_every=20))
        True
        >>> p.holds(Params.from_kwargs(mu=1.0, n=4000, floor="fixed"))
        False
        """
        flat = params.flat()
        want = {k: v[0] for k, v in self.grid.items() if k not in SPACINGS}
        want.setdefault("mu_floor", None)
        return all(flat.get(k) == v for k, v in want.items()) and is_default_reading(params)


#: issue 11's points, in its order: the base-pressure dip at N = 4000 (mu = 1, mu = 0.1,
#: mu = 1 with mu_f = 4) until the dip's standard error is below 0.07 or 150 piles; then
#: tan(phi) at N = 3000 for eight mu, 8 piles each (the Pade law at the paper's own N)
TAN_MUS = (0.01, 0.03, 0.1, 0.2, 0.35, 0.6, 1.0, 2.0)
POINTS: tuple[PaperPoint, ...] = (
    PaperPoint("dip mu=1 N=4000", {"mu": [1.0], "n": [4000]}),
    PaperPoint("dip mu=0.1 N=4000", {"mu": [0.1], "n": [4000]}),
    PaperPoint("dip mu=1 mu_f=4 N=4000", {"mu": [1.0], "mu_floor": [4.0], "n": [4000]}),
    *(
        PaperPoint(f"tan phi mu={m:g} N=3000", {"mu": [m], "n": [3000]}, None, 0.0, 8, 8)
        for m in TAN_MUS
    ),
)


def points_campaign_dict(
    points: tuple[PaperPoint, ...] = POINTS, done: dict[str, int] | None = None
) -> dict[str, Any]:
    """The campaign of the points with ``done[name]`` piles each (default: every point at
    its pile cap, the most the driver grows), as Campaign.from_dict takes it."""
    done = {p.name: p.max_piles for p in points} if done is None else done
    grids = [p.grid_with(done[p.name]) for p in points if done.get(p.name, 0) > 0]
    # the protocol pinned: every pile of a point grows under one, whatever the defaults
    base = {"snapshot_every": 100, **PROTOCOLS[PAPER_PROTOCOL]}
    return {"name": PAPER_CAMPAIGN_NAME, "base": base, "grid": grids}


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
    "stress": stress_campaign_dict(),
}

#: the modules of :mod:`.quantities` each scale's report is made of (:mod:`.registry`):
#: every scale but ``paper`` has the full table; ``paper`` its points, the Pade law at its
#: N and the roughness of its dip piles (with the cost and what is still short, :mod:`.cost`)
TABLE_QUANTITIES = (
    "stress_ensembles",
    "sandpiles",
    "angle",
    "forcechains",
    "bifurcations",
    "roughness",
    "window_roughness",
    "s_m",
    "dip",
    "artefact",
    "floor_friction",
    "muf_mechanism",
    "psi_centre",
    "size_laws",
    "stability",
    "collapse",
    "sizecollapse",
    "stress_fields",
    "theory",
    "closures",
    "bottom_closure",
    "robustness",
)
PAPER_QUANTITIES = ("paper_points", "paper_tanphi", "paper_roughness")
QUANTITIES: dict[str, tuple[str, ...]] = {
    name: PAPER_QUANTITIES if name == "paper" else TABLE_QUANTITIES for name in SCALES
}


def scale_names() -> tuple[str, ...]:
    return tuple(SCALES)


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
