"""Section 8 of the engine issue at a useful size: each stiff or extreme case grown to
N grains in a subprocess under a time limit; what happened, as a markdown table.

    python benchmarks/stability_matrix.py --n 200 --out docs/stability
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from floor_study import grow_one  # noqa: E402

KN, KT = 0.1, 0.05
CASES = {
    "mu = 0": {"mu": 0.0},
    "mu = 1e-3": {"mu": 1e-3},
    "mu = 1 (reference)": {"mu": 1.0},
    "mu = 100": {"mu": 100.0},
    "K_T = 0": {"k_t": 0.0},
    "K_T = K_N": {"k_t": KN},
    "K_T = 10 K_N": {"k_t": 10 * KN},
    "K_N x 100 (stiff)": {"k_n": 100 * KN, "k_t": 100 * KT},
    "g x 50 (deep overlaps)": {"g": 0.05},
    "size ratio 1.0": {"radius_large": 1.0, "mass_large": 1.0},
    "size ratio 3.0": {"radius_large": 3.0, "mass_large": 9.0},
    "zero noise": {"noise": 0.0},
    "mu_f = 0 (frictionless floor)": {"mu_floor": 0.0, "floor": "rolling"},
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--limit", type=float, default=120.0)
    ap.add_argument("--out", type=Path, default=Path("docs/stability"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for k, (name, params) in enumerate(CASES.items()):
        rec = args.out / f"case{k:02d}.h5"
        row = grow_one(rec, args.limit, n=args.n, **params)
        rec.unlink(missing_ok=True)
        rows.append({"case": name, **row})
        print(json.dumps(rows[-1]), flush=True)
    (args.out / "stability.json").write_text(json.dumps(rows, indent=1))
    lines = [
        "| case | grains | unconverged | iterations | tan(phi) | on floor | width/height "
        "| seconds | status |",
        "|" + "---|" * 9,
    ]
    for r in rows:
        tan = f"{r['tan_phi']:.3f}" if r.get("tan_phi", math.nan) == r.get("tan_phi") else "—"
        wh = f"{r['width'] / r['height']:.1f}" if r.get("height") else "—"
        lines.append(
            f"| {r['case']} | {r['grains']} | {r.get('unconverged', '—')} | "
            f"{r.get('iterations', '—')} | {tan} | {r.get('on_floor', '—')} | {wh} | "
            f"{r['seconds']:.0f} | {r['status']} |"
        )
    (args.out / "stability.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
