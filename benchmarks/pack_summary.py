"""A campaign summary packed small enough to commit: every group, dataset and attribute
copied as it is, the arrays gzip-compressed (the numbers are bit for bit the same; the
quick scale's 14 MB summary packs to under 4 MB).

Run:  python benchmarks/pack_summary.py campaigns/quick/summary.h5 tests/data/quick_summary.h5

The committed report of a scale is rebuilt from its packed summary by the tests
(tests/test_committed_reports.py).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import h5py


def pack(src: Path, dst: Path) -> Path:
    """Copy ``src`` to ``dst`` with every array of more than 16 values gzip-compressed."""
    tmp = dst.with_name(f".{dst.name}.tmp")
    with h5py.File(src, "r") as a, h5py.File(tmp, "w") as b:
        b.attrs.update(a.attrs)

        def copy(name: str, obj) -> None:
            if isinstance(obj, h5py.Group):
                b.require_group(name).attrs.update(obj.attrs)
                return
            big = obj.shape and obj.size > 16 and obj.dtype.kind in "fiub"
            kw = {"compression": "gzip", "compression_opts": 9, "shuffle": True} if big else {}
            b.create_dataset(name, data=obj[()], **kw).attrs.update(obj.attrs)

        a.visititems(copy)
    tmp.replace(dst)
    return dst


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary", type=Path)
    ap.add_argument("out", type=Path)
    args = ap.parse_args()
    out = pack(args.summary, args.out)
    size, before = out.stat().st_size / 1e6, args.summary.stat().st_size / 1e6
    print(f"{out}: {size:.2f} MB (from {before:.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
