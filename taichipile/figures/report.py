"""The markdown report: every measured number of the campaign next to the paper's.

The rows and the discussion come from the quantity modules of :mod:`.registry`, in its
order (:func:`comparisons`); :func:`write_report` renders them with the figures and the
points table. This module owns what the modules share: :class:`Row`, :func:`fmt`, the
verdict rules (:func:`verdict`, :func:`fit_note`), :func:`unavailable` and
:func:`paragraphs`. Every number comes from the summary; the paper's are quoted from its
text (``taichipile.paper``) with the precision it gives them (``2.5`` is read as
2.5 +- 0.05), and a row is *consistent* when the two differ by less than twice the
combined uncertainty.

>>> fmt(0.4251, 0.0043)
'0.4251 \u00b1 0.0043'
>>> verdict(2.6, 0.02, 2.5, "2.5")  # 0.1 against hypot(0.02, 0.05): within 2 sigma
'consistent (1.9\u03c3)'
>>> verdict(2.7, 0.02, 2.5, "2.5")
'**differs** (3.7\u03c3)'
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import analysis as an
from . import extract as ex
from .extract import Data

FAILURES = (ValueError, RuntimeError, ArithmeticError, np.linalg.LinAlgError)


def _precision(text: str) -> float:
    """Half a unit of the last digit of a quoted number ('2.5' -> 0.05, '24' -> 0.5)."""
    t = text.strip().lstrip("~\u2248")
    if "." in t:
        return 0.5 * 10 ** -(len(t.split(".")[1]))
    return 0.5


def fmt(v: float, e: float | None = None, unit: str = "") -> str:
    """``v +- e`` with e to 2 significant digits (v to the same decimal)."""
    if v is None or not np.isfinite(v):
        return "n/a"
    if e is None or not np.isfinite(e) or e <= 0:
        return f"{v:.4g}{unit}"
    d = max(0, 1 - int(math.floor(math.log10(e))))
    d = min(d, 8)
    return f"{v:.{d}f} \u00b1 {e:.{d}f}{unit}"


@dataclass
class Row:
    """One comparison: ``label`` (starting with one of the registry's ROW_LABELS where it
    is one of those), the paper's text, the measured text, where it comes from, and the
    verdict."""

    label: str
    paper: str
    measured: str
    source: str
    verdict: str
    value: float = float("nan")
    err: float = float("nan")
    paper_value: float | None = None
    notes: list[str] = field(default_factory=list)


def verdict(v: float, e: float, paper: float | None, paper_text: str | None) -> str:
    """'consistent (k sigma)' within 2 combined uncertainties (e and the paper's printed
    precision), else '**differs**'; '-' with nothing to compare."""
    if paper is None or not np.isfinite(v):
        return "-"
    prec = _precision(paper_text) if paper_text else 0.0
    tot = math.hypot(e if np.isfinite(e) else 0.0, prec)
    if tot <= 0:
        return "no error bar"
    k = abs(v - paper) / tot
    if not np.isfinite(e):
        return f"{'close' if k <= 2 else 'differs'} (no error bar; {k:.1f}x the paper's precision)"
    return f"consistent ({k:.1f}\u03c3)" if k <= 2 else f"**differs** ({k:.1f}\u03c3)"


def fit_note(verdict_text: str, quality: an.FitQuality) -> str:
    """A fitted parameter's verdict, unless its fit fails the chi^2 test: then the law does
    not describe the points and its parameters are compared with nothing."""
    if quality.rejected:
        return f"**fit rejected** ({quality.text()}): no verdict on its parameters"
    return verdict_text


def unavailable(label: str, paper: str, why: str) -> Row:
    """The row of a quantity that the campaign cannot give, saying why."""
    return Row(label, paper, "not measured", why, "-")


def paragraphs(data: Data, *items: Callable[[Data], list[str]]) -> list[str]:
    """The discussion paragraphs of ``items`` (``_d_<what>(data)`` each); one that fails
    says so in one line instead."""
    out = []
    for item in items:
        try:
            out += item(data)
        except FAILURES as e:
            out.append(f"({item.__name__[3:]}: no discussion, {type(e).__name__}: {e})")
    return out


@dataclass
class Comparison:
    rows: list[Row]
    discussion: list[str]


def comparisons(data: Data) -> Comparison:
    """All the rows and the discussion for one campaign: every quantity of the registry
    in its order (see ``registry.ROW_LABELS``)."""
    from .registry import QUANTITIES

    def why(e: BaseException) -> str:
        return str(e) if isinstance(e, ex.Unavailable) else f"{type(e).__name__}: {e}"

    rows: list[Row] = []
    disc: list[str] = []
    for q in QUANTITIES:
        try:
            rows += q.rows(data)
        except FAILURES as e:
            rows.append(unavailable(q.NAME, "-", why(e)))
        try:
            disc += q.discussion(data)
        except FAILURES as e:
            disc.append(f"({q.NAME}: no discussion, {why(e)})")
    return Comparison(rows, disc)


# --------------------------------------------------------------------------- writing
def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(
    data: Data,
    comp: Comparison,
    figures: dict[str, str],
    scale: str,
    timings: dict[str, float] | None = None,
) -> str:
    s = data.summary
    lines = [
        f"# taichipile against the paper: campaign `{data.label}` (scale `{scale}`)",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M', time.localtime())} by "
        f"`taichipile figures --scale {scale}` from `{data.root}/summary.h5` "
        f"(updated {time.strftime('%Y-%m-%d %H:%M', time.localtime(s.updated))}): "
        f"{data.n_piles()} piles in {len(data.all_points())} parameter points"
        + (
            f", {len(s.skipped)} recordings skipped (not measurable: listed at the end)"
            if s.skipped
            else ""
        )
        + ". Every measured number below comes from that summary; the paper's are quoted from "
        "its text. Errors are one standard error over piles (fits: one standard deviation of "
        "the fitted parameter). A row is *consistent* when the two differ by less than twice "
        "the combined uncertainty, the paper's read as half a unit of its last quoted digit.",
        "",
    ]
    from .registry import caveats

    try:
        lines += [part for line in caveats(data) for part in (line, "")]  # paragraphs
    except FAILURES as e:
        lines += [f"(caveats: none drawn, {type(e).__name__}: {e})", ""]
    gt = ex.growth_time(data)
    if gt is not None:
        lines += [
            f"Growth (from the campaign index): {gt['piles']:.0f} piles, "
            f"{gt['pile_seconds'] / 3600:.2f} pile-hours, {gt['span'] / 60:.0f} min from the "
            "first start to the last finish.",
            "",
        ]
    if timings:
        lines += [
            "This run: " + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items()) + ".",
            "",
        ]
    lines += [
        "## Measured against the paper",
        "",
        "| quantity | paper | measured | from | verdict |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in comp.rows:
        lines.append(
            f"| {_cell(r.label)} | {_cell(r.paper)} | {_cell(r.measured)} | {_cell(r.source)} | "
            f"{_cell(r.verdict)} |"
        )
    lines += ["", "## Where the numbers differ, and what the data say about why", ""]
    lines += [f"- {d}" for d in comp.discussion]
    lines += ["", "## Figures", ""]
    for name, status in figures.items():
        if status == "ok":
            lines += [f"### {name}", "", f"![{name}]({name}.png)", ""]
        else:
            lines += [f"### {name}", "", f"Not drawn: {status}", ""]
    lines += [
        "## Parameter points",
        "",
        "| family | mu | N | mu_f | piles | tan phi | point |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in ex.describe_points(data):
        lines.append(
            f"| {r['family']} | {r['mu']:g} | {r['n']} | {r['mu_f']:g} | {r['piles']} | "
            f"{fmt(r['tan_phi'], r['tan_phi_err'])} | `{r['point']}` |"
        )
    if s.skipped:
        lines += ["", "Skipped recordings:", ""]
        lines += [f"- `{k}`: {_cell(v)}" for k, v in sorted(s.skipped.items())]
    lines.append("")
    return "\n".join(lines)


def write_report(
    data: Data,
    out: Path,
    figures: dict[str, str],
    scale: str,
    timings: dict[str, float] | None = None,
) -> Path:
    comp = comparisons(data)
    text = render_markdown(data, comp, figures, scale, timings)
    path = Path(out) / "report.md"
    tmp = path.with_name(".report.md.tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path
