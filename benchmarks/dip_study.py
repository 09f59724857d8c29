"""The base-pressure dip of campaign points three ways, from their summaries.

    taichipile ensemble run --grid mu=1 n=2000 --seeds 24 --set snapshot_every=100 \\
        --name dip-n2000 --out campaigns/dip2000
    taichipile ensemble aggregate campaigns/dip2000
    python benchmarks/dip_study.py campaigns/laptop campaigns/dip2000 --mu 1 \\
        --out docs/dip_study

For every standard point at ``--mu`` (all mu if not given): the dip of the footprint
profile (``an.base_pressure``'s default), of the size-matched small-grain profile and of
the cell-sum profile, the small/large floor-pressure ratio r, and what a small centre
grain alone would read, (1 - r) x (fraction of small centre grains) x peak. Writes
``dip_study.md`` (the table) and ``dip_study.png`` (the folded footprint and small-grain
profiles against |x| / x_max) into ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from taichipile.figures import extract as ex
from taichipile.figures.quantities import dip

ROOT = Path(__file__).resolve().parents[1]  # the checkout (results, docs)

METHODS = ("footprint", "small", "cell_sum")


def _fmt(d) -> str:
    if not np.isfinite(d.depth):
        return "-"
    if not np.isfinite(d.err):
        return f"{d.depth:.2f}"
    return f"{d.depth:.2f} ± {d.err:.2f} ({d.significance:.1f}σ)"


def rows(campaigns: list[Path], mu: float | None) -> list[tuple]:
    out = []
    for root in campaigns:
        data = ex.load(root)
        for (m, n), pt in sorted(data.standard.items()):
            if mu is not None and not np.isclose(m, mu):
                continue
            dips = {k: dip.dip(pt, k) for k in METHODS}
            fc = dip.floor_cells(pt)
            size_only = (1 - fc.size_bias) * fc.centre_small * dips["footprint"].peak
            out.append((root.name, m, n, pt, dips, fc, size_only))
    return out


def table(found: list[tuple]) -> str:
    head = (
        "| campaign | mu | N | piles | dip (footprint) | from the small first grain alone "
        "| size-matched dip | cell-sum dip | r = p_small / p_large |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n"
    )
    body = "".join(
        f"| {name} | {m:g} | {n} | {pt.n_piles} | {_fmt(d['footprint'])} | {so:.2f} | "
        f"{_fmt(d['small'])} | {_fmt(d['cell_sum'])} | {fc.size_bias:.3f} ± "
        f"{fc.size_bias_err:.3f} |\n"
        for name, m, n, pt, d, fc, so in found
    )
    return head + body


def figure(found: list[tuple], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4.2), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, method, title in zip(
        axes, ("footprint", "small"), ("all floor grains", "small floor grains only")
    ):
        for _name, m, n, pt, *_rest in found:
            bp = pt.summary.base_pressure(folded=True, method=method)
            x_max = float(pt.summary.mean("x_max"))
            ok = np.isfinite(bp["p"]) & (bp["x"] <= x_max)
            ax.errorbar(
                bp["x"][ok] / x_max,
                bp["p"][ok],
                yerr=bp["err"][ok],
                fmt="o-",
                ms=2.5,
                lw=0.8,
                capsize=1.5,
                label=f"μ = {m:g}, N = {n} ({pt.n_piles} piles)",
            )
        ax.set_xlabel("|x| / x_max")
        ax.set_title(f"footprint pressure, {title}", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("p / (M g / 2 x_max), folded")
    axes[0].legend(fontsize=7)
    fig.suptitle("base pressure near the axis: all grains against size-matched", fontsize=10)
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("campaigns", nargs="+", type=Path)
    ap.add_argument("--mu", type=float, help="only this mu (default: every mu)")
    ap.add_argument("--out", type=Path, help="write dip_study.md and dip_study.png here")
    args = ap.parse_args(argv)
    found = rows(args.campaigns, args.mu)
    if not found:
        ap.error("no standard point matches")
    text = table(found)
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "dip_study.md").write_text(text)
        figure(found, args.out / "dip_study.png")
        print(f"wrote {args.out}/dip_study.md and dip_study.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
