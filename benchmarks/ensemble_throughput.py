"""Campaign throughput: piles per hour with 1 and 2 workers, the ensemble layer's overhead
against growing the same piles in a plain loop, and the aggregation's memory.

    python benchmarks/ensemble_throughput.py                     # N = 1000, mu = 1 (slow)
    python benchmarks/ensemble_throughput.py --n 50 --piles 2    # a quick check

Run it alone on the machine (it measures wall time). Four measurements, one after the
other, each in fresh processes:

1. **plain loop**: one subprocess starts Taichi with one thread and grows the piles
   (seeds 0 .. P-1) one after the other with ``taichipile.growth.grow``, writing each
   recording; wall time from before the process starts to its end.
2. **campaign, 1 worker**: ``run_campaign`` of the same piles on a LocalCluster of one
   worker (one Taichi thread), wall time including the cluster's start and stop.
3. **campaign, 2 workers**: the same piles, two workers.
4. **aggregation memory**: ``aggregate`` over campaigns of k x P piles (the recordings of
   step 3 hard-linked under k x P names) with tracemalloc's peak, k = 1, 4, 16.

Overhead = (campaign with 1 worker - plain loop) / plain loop: the same piles, the same
single thread, so the difference is the ensemble layer (cluster, scheduling, index,
events). Also reported per pile: the growth time the worker measured against the loop's.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

from taichipile import ensemble as ens
from taichipile.ensemble.index import Index

ROOT = Path(__file__).resolve().parents[1]  # the checkout (results, docs)


def loop_child(spec: str) -> None:
    """Subprocess mode: grow the piles one after the other, print JSON timings."""
    import contextlib
    import io

    from taichipile.engine import init
    from taichipile.growth import grow
    from taichipile.params import Params

    cfg = json.loads(spec)
    with contextlib.redirect_stdout(io.StringIO()):
        init(arch="cpu", threads=1)
    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    seconds = []
    for seed in range(cfg["piles"]):
        p = Params.from_kwargs(**cfg["params"], seed=seed)
        t0 = time.perf_counter()
        grow(p, recording=out / f"s{seed}.h5")
        seconds.append(time.perf_counter() - t0)
    print(json.dumps({"seconds": seconds}))


def plain_loop(params: dict, piles: int, out: Path) -> dict:
    spec = json.dumps({"params": params, "piles": piles, "out": str(out)})
    t0 = time.perf_counter()
    r = subprocess.run(
        [sys.executable, __file__, "--_loop", spec], capture_output=True, text=True, cwd=ROOT
    )
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"plain loop failed: {r.stderr.strip()[-2000:]}")
    per = json.loads(r.stdout.strip().splitlines()[-1])["seconds"]
    return {"wall": wall, "grow_seconds": per}


def campaign(params: dict, piles: int, out: Path, workers: int) -> dict:
    camp = ens.Campaign.from_dict(
        {"name": f"bench{workers}", "seeds": piles, "base": params, "grid": [{}]}
    )
    t0 = time.perf_counter()
    client, cluster = ens.connect(workers=workers)
    t1 = time.perf_counter()
    res = ens.run_campaign(camp, out, client=client)
    t2 = time.perf_counter()
    client.close()
    cluster.close()
    t3 = time.perf_counter()
    if not res.ok:
        raise SystemExit(f"campaign with {workers} workers failed: {res.failed}")
    tasks = res.index.tasks.values()
    return {
        "wall": t3 - t0,
        "start": t1 - t0,
        "run": t2 - t1,
        "stop": t3 - t2,
        "grow_seconds": [t.seconds for t in tasks],
        "threads": sorted({t.threads for t in tasks}),
    }


def aggregation_memory(src: Path, factors: list[int]) -> list[dict]:
    """Peak traced memory of aggregate() over k x P piles (hard links of src's piles)."""
    idx = Index.load(src)
    base = list(idx.tasks.values())
    rows = []
    for k in factors:
        d = Path(tempfile.mkdtemp(prefix="aggmem", dir=src.parent))
        (d / "piles").mkdir()
        new = Index(d, idx.campaign)
        for c in range(k):
            for t in base:
                rec = ens.TaskRecord(**{**t.__dict__})
                rec.name = f"{t.name}-copy{c}"
                rec.recording = f"piles/{rec.name}.h5"
                os.link(src / t.recording, d / rec.recording)
                new.tasks[rec.name] = rec
        new.save()
        tracemalloc.start()
        t0 = time.perf_counter()
        rep = ens.aggregate(d)
        secs = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        rows.append(
            {
                "piles": len(new.tasks),
                "peak_mb": peak / 2**20,
                "seconds": secs,
                "added": len(rep.added),
                "skipped": len(rep.skipped),
            }
        )
        shutil.rmtree(d)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--mu", type=float, default=1.0)
    ap.add_argument("--piles", type=int, default=4, help="piles per measurement")
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--out", type=Path, default=None, help="scratch directory (default: tmp)")
    ap.add_argument("--json", type=Path, help="write the results here")
    ap.add_argument("--_loop", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args._loop:
        loop_child(args._loop)
        return 0
    load = os.getloadavg()[0]
    if load > 1.0:
        print(f"warning: load average {load:.1f}: timings will be noisy", file=sys.stderr)
    scratch = args.out or Path(tempfile.mkdtemp(prefix="ensbench"))
    if scratch.exists() and args.out is not None:
        shutil.rmtree(scratch)
    scratch.mkdir(parents=True, exist_ok=True)
    params = {"n": args.n, "mu": args.mu}
    workers = [int(w) for w in args.workers.split(",")]
    result = {"n": args.n, "mu": args.mu, "piles": args.piles, "cpus": os.cpu_count()}
    print(f"N = {args.n}, mu = {args.mu:g}, {args.piles} piles per run, {os.cpu_count()} CPUs")
    loop = plain_loop(params, args.piles, scratch / "loop")
    result["loop"] = loop
    print(
        f"plain loop      : {loop['wall']:8.1f} s  {3600 * args.piles / loop['wall']:8.1f} piles/h"
    )
    for w in workers:
        c = campaign(params, args.piles, scratch / f"campaign{w}", w)
        result[f"campaign_{w}"] = c
        print(
            f"campaign, {w} wkr: {c['wall']:8.1f} s  {3600 * args.piles / c['wall']:8.1f} piles/h"
            f"  (cluster start {c['start']:.1f} s, run {c['run']:.1f} s, stop {c['stop']:.1f} s;"
            f" Taichi threads per worker: {c['threads']})"
        )
    if 1 in workers:
        c1 = result["campaign_1"]
        over = (c1["wall"] - loop["wall"]) / loop["wall"]
        per = (sum(c1["grow_seconds"]) - sum(loop["grow_seconds"])) / sum(loop["grow_seconds"])
        fixed_c = c1["wall"] - sum(c1["grow_seconds"])
        fixed_l = loop["wall"] - sum(loop["grow_seconds"])
        result["overhead"] = over
        result["grow_time_difference"] = per
        result["fixed_seconds"] = {"campaign_1": fixed_c, "loop": fixed_l}
        print(f"overhead of the ensemble layer (1 worker vs loop, wall): {100 * over:+.1f} %")
        print(
            f"  outside growth: campaign {fixed_c:.1f} s (cluster, imports, Taichi start, "
            f"scheduling), loop {fixed_l:.1f} s (process, imports, Taichi start)"
        )
        print(f"  growth time inside the tasks vs in the loop: {100 * per:+.1f} %")
    src = scratch / f"campaign{workers[-1]}"
    mem = aggregation_memory(src, [1, 4, 16])
    result["aggregation_memory"] = mem
    for row in mem:
        print(
            f"aggregate {row['piles']:4d} piles: peak {row['peak_mb']:7.2f} MB traced, "
            f"{row['seconds']:.2f} s ({row['skipped']} skipped)"
        )
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    if args.out is None:
        shutil.rmtree(scratch)
    return 0


if __name__ == "__main__":
    sys.exit(main())
