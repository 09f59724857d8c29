"""The committed reports come out of the code from committed summaries (issue 21).

``docs/figures/quick/report.md`` is rebuilt here from ``tests/data/quick_summary.h5``, the
quick campaign's summary packed by ``benchmarks/pack_summary.py`` (the quick campaign is
deterministic: ``taichipile figures --scale quick`` regrows the same piles). Every row of
its table whose quantity reads the summary only must come back with the same paper
text, measured text, source and verdict; the rows of the quantities that read whole
recordings (not committed: 8 MB) must say that they are missing, never a different
number. The parameter points table and the header's counts must match too.

The laptop, paper and stress reports cannot be rebuilt here: their campaigns (and
summaries) were lost with the machine that grew them. Their code paths run on synthetic
campaigns in tests/test_paper_scale.py, tests/test_stress_scale.py and
tests/test_figures.py.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from taichipile.figures import extract as ex
from taichipile.figures.report import _cell, comparisons
from taichipile.figures.rows import fmt

ROOT = Path(__file__).resolve().parents[1]
QUICK_SUMMARY = ROOT / "tests" / "data" / "quick_summary.h5"
QUICK_REPORT = ROOT / "docs" / "figures" / "quick" / "report.md"
TABLE = "## Measured against the paper"
#: the quantities whose rows need the recordings (label prefix -> module NAME)
FROM_RECORDINGS = {
    "bifurcation length": "bifurcations",
    "roughness exponent alpha (window W(l)": "window_roughness",
    "base-pressure dip (floor-row artefact": "artefact",
    "floor friction mu_f:": "muf_mechanism",
}


def table(text: str, header: str, width: int) -> list[list[str]]:
    """The cells of the markdown table under ``header`` (rows of ``width`` cells)."""
    out, inside = [], False
    for line in text.splitlines():
        if line.startswith("## "):
            inside = line.strip() == header
            continue
        if inside and line.startswith("| ") and not line.startswith("| ---"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
            if len(cells) == width:
                out.append(cells)
    return out[1:]  # the header row


def needs_recordings(label: str) -> str | None:
    return next((q for p, q in FROM_RECORDINGS.items() if label.startswith(p)), None)


@pytest.fixture(scope="module")
def rebuilt(tmp_path_factory):
    """The quick report's rows from the committed summary alone (no index, no piles)."""
    if not QUICK_SUMMARY.exists():
        pytest.fail(f"{QUICK_SUMMARY} is missing: see benchmarks/pack_summary.py")
    data = ex.load(tmp_path_factory.mktemp("quick"), QUICK_SUMMARY, label="figures-quick")
    return data, comparisons(data)


def test_the_quick_reports_rows_rebuild_from_its_committed_summary(rebuilt):
    data, comp = rebuilt
    committed = table(QUICK_REPORT.read_text(), TABLE, 5)
    assert len(committed) > 100
    got = [[_cell(r.label), _cell(r.paper), _cell(r.measured), _cell(r.source), _cell(r.verdict)]
           for r in comp.rows]  # fmt: skip
    by_label = {}
    for cells in got:
        by_label.setdefault(cells[0], []).append(cells)
    compared = 0
    for cells in committed:
        quantity = needs_recordings(cells[0])
        if quantity is None:
            assert by_label.get(cells[0]), f"row {cells[0]!r} is not rebuilt"
            assert by_label[cells[0]].pop(0) == cells, cells[0]
            compared += 1
        else:  # the quantity says why it has no rows, it does not make up others
            missing = by_label.get(quantity)
            assert missing and missing[0][2] == "not measured", cells[0]
            assert "index" in missing[0][3] or "recording" in missing[0][3], missing[0][3]
    assert compared >= 110
    # nothing rebuilt that the committed report does not have
    extra = [k for k, v in by_label.items() if v and k not in FROM_RECORDINGS.values()]
    assert not extra, extra


def test_the_quick_reports_points_and_counts_rebuild(rebuilt):
    data, _ = rebuilt
    text = QUICK_REPORT.read_text()
    committed = table(text, "## Parameter points", 7)
    rows = ex.describe_points(data)
    assert [
        [r["family"], f"{r['mu']:g}", str(r["n"]), f"{r['mu_f']:g}", str(r["piles"]),
         fmt(r["tan_phi"], r["tan_phi_err"]), f"`{r['point']}`"]
        for r in rows
    ] == committed  # fmt: skip
    assert f"{data.n_piles()} piles in {len(data.all_points())} parameter points" in text
    # the report names its campaign as the command's argument, no absolute path
    assert "from `campaigns/quick/summary.h5`" in text and "/work/" not in text


def test_every_committed_report_names_its_campaign_without_a_machine_path():
    for report in sorted((ROOT / "docs" / "figures").rglob("report.md")):
        first = report.read_text().splitlines()[2]
        assert "from `campaigns/" in first, (report, first)


#: the roughness rows whose verdict issue 21's rule changes in the reports it cannot
#: rebuild (their campaigns are lost): a pooled W(L) fit that rejects the power law
#: beside a per-pile mean that was judged anyway (the quick report, regrown, is rebuilt
#: above with issue 22's growth rows)
LISTED_FIXES = {
    "laptop/report.md": {
        "roughness exponent alpha at mu = 0.01",
        "roughness exponent alpha at mu = 0.03",
    },
    "stress/report/report.md": {"roughness exponent alpha at mu = 0.01"},
    "paper/2026-12-15/report.md": set(),
}
POOLED = re.compile(r"pooled W\(L\) fit .*\(chi2/dof = ([0-9.e+-]+) over (\d+) dof")
MEASURED = re.compile(r"^(-?[0-9.]+) \u00b1 ([0-9.]+)$")


@pytest.mark.parametrize("report", sorted(LISTED_FIXES))
def test_the_verdict_rule_on_the_printed_numbers_of_the_reports_it_cannot_rebuild(report):
    """For every growth-roughness row of a committed report, the one verdict rule applied
    to the numbers the row prints (alpha, its error, the paper's alpha and its printed
    precision, the pooled fit's chi^2) gives the committed verdict, except the listed bug
    fixes, where it gives 'fit rejected'."""
    from taichipile import analysis as an
    from taichipile import paper

    text = (ROOT / "docs" / "figures" / report).read_text()
    seen, changed = 0, set()
    for line in text.splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if len(cells) < 5 or not (m := POOLED.search(cells[-2])):
            continue
        label, quoted, measured, verdict = cells[0], cells[1], cells[2], cells[-1]
        v, e = (float(x) for x in MEASURED.match(measured).groups())
        fit = an.fit_quality(float(m.group(1)), int(m.group(2)))
        ref = quoted.removeprefix("\u2248 ")
        numeric = re.fullmatch(r"[0-9.]+", ref)
        new = an.verdict(
            v, e, float(ref) if numeric else None, paper.printed_precision(ref), fit=fit
        )
        old = "fit rejected" if "fit rejected" in verdict else verdict.strip("*").split(" ")[0]
        old = old.strip("*") if old != "-" else "no reference"
        seen += 1
        if new.kind != old:
            assert new.kind == "fit rejected", (label, old, new.kind)
            changed.add(label)
    assert seen >= 1
    assert changed == LISTED_FIXES[report]
