"""Which verdicts changed between two reports of ``taichipile figures`` (the table under
"Measured against the paper"): rows matched by their quantity label.

Run:  python benchmarks/verdict_changes.py OLD_REPORT.md NEW_REPORT.md [--all]

Prints a markdown table of every row whose verdict changed (with --all, every row), then
the rows found in only one of the two. A verdict is compared by its word (consistent,
differs, rejected, ...), not by its number of sigma.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

HEADER = "## Measured against the paper"


def rows(path: Path) -> dict[str, tuple[str, str, str]]:
    """label -> (paper, measured, verdict) of the report's comparison table."""
    out: dict[str, tuple[str, str, str]] = {}
    inside = False
    for line in path.read_text().splitlines():
        if line.startswith("## "):
            inside = line.strip() == HEADER
            continue
        if not inside or not line.startswith("| ") or line.startswith("| ---"):
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if len(cells) != 5 or cells[0] == "quantity":
            continue
        label, paper, measured, _source, verdict = cells
        key, k = label, 2
        while key in out:  # a label repeated: keep both, in order
            key, k = f"{label} [{k}]", k + 1
        out[key] = (paper, measured, verdict)
    return out


def word(verdict: str) -> str:
    """The verdict without its emphasis and number: 'consistent', 'differs', ..."""
    text = re.sub(r"\*", "", verdict).strip()
    text = re.sub(r"\s*\([^)]*\)", "", text)  # '(1.9σ)', '(p = 0.3)'
    return text.strip().lower() or "-"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path)
    ap.add_argument("--all", action="store_true", help="every row, changed or not")
    args = ap.parse_args()
    old, new = rows(args.old), rows(args.new)
    print("| quantity | old verdict | new verdict | old measured | new measured |")
    print("|---|---|---|---|---|")
    changed = 0
    for label in (k for k in new if k in old):
        (_, m0, v0), (_, m1, v1) = old[label], new[label]
        if args.all or word(v0) != word(v1):
            changed += word(v0) != word(v1)
            print(f"| {label} | {v0} | {v1} | {m0} | {m1} |")
    print(f"\n{changed} verdicts changed among {sum(k in old for k in new)} rows in both.\n")
    for what, a, b in (("only in the old report", old, new), ("only in the new report", new, old)):
        only = [k for k in a if k not in b]
        print(f"{len(only)} rows {what}:")
        print("".join(f"\n- {k}: {a[k][2]} ({a[k][1]})" for k in only) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
