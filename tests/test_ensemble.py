"""The ensemble layer: campaigns, dask execution with resume, streaming aggregation.

Runs without the engine (a stand-in growth with grow()'s contract, tests/ensemble_fakes.py);
the tests marked ``engine`` grow real tiny piles and run once taichipile.engine exists.
One LocalCluster (2 workers) is shared by the module.
"""

from __future__ import annotations

import importlib.util
import json
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest
from ensemble_fakes import (
    die_once_fake,
    die_once_real,
    fail_for_seed,
    fake_grow,
    note_status_mid_pile,
)
from recording_helpers import assert_same_recording

import taichipile as tp
from taichipile import ensemble as ens
from taichipile.analysis.roughness import growth_table
from taichipile.ensemble.campaign import Campaign, CampaignError
from taichipile.ensemble.index import CampaignDirError, CampaignLock, Index, TaskRecord

ROOT = Path(__file__).resolve().parents[1]
APP = [sys.executable, str(ROOT / "apps/ensemble.py")]
HAVE_ENGINE = importlib.util.find_spec("taichipile.engine") is not None
engine = pytest.mark.skipif(not HAVE_ENGINE, reason="taichipile.engine has not landed yet")
TINY = ["checkpoint_every=10", "snapshot_every=5"]


@pytest.fixture(scope="module")
def client():
    c, cluster = ens.connect(workers=2)
    yield c
    c.close()
    cluster.close()


def _camp(n=30, seeds=3, mus="0.1,1"):
    return Campaign.from_cli([f"mu={mus}", f"n={n}"], seeds=seeds, base=TINY)


def _plain_loop(camp: Campaign, root: Path, grow) -> dict[str, Path]:
    out = {}
    for t in camp.tasks():
        path = root / t.recording
        path.parent.mkdir(parents=True, exist_ok=True)
        grow(t.params, recording=path)
        out[t.name] = path
    return out


# --------------------------------------------------------------------------- campaigns
TOML = """
name = "sweep"
seeds = 2
[base]
floor = "fixed"
n = 20
[[grid]]
mu = [0.1, 1]
[[grid]]
mu = [1.0]
n = [20, 40]
seeds = [0, 5]
"""


def test_campaign_from_toml_grids_seeds_and_names(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text(TOML)
    camp = Campaign.from_toml(f)
    tasks = camp.tasks()
    # grid 1: 2 mu x seeds 0,1; grid 2: 2 n x seeds 0,5; (mu=1, n=20, seed 0) is shared
    assert len(tasks) == 4 + 4 - 1
    assert len({t.name for t in tasks}) == len(tasks)
    assert {t.seed for t in tasks if t.overrides["n"] == 40} == {0, 5}
    # names depend on the parameters only: 1 and 1.0, CLI and TOML, name the same pile
    cli = Campaign.from_cli(["mu=1", "n=20"], seeds="0,1", base=["floor=fixed"])
    assert {t.name for t in cli.tasks()} <= {t.name for t in tasks}
    assert all(t.params.model.mu == 1.0 for t in cli.tasks())
    assert len(camp.points()) == 3
    again = Campaign.from_dict(camp.to_dict())
    assert [t.name for t in again.tasks()] == [t.name for t in tasks]


@pytest.mark.parametrize(
    "text, match",
    [
        ("[grid]\nmuu = [1]", "unknown parameter 'muu'"),
        ("[grid]\nmu = [0.1, -1]", r"point mu=-1.0: mu=-1.0 is out of range"),
        ("[base]\nn = 0", "n=0 is out of range"),
        ("[grid]\nfloor = ['fixed', 'sticky']", "floor='sticky' is invalid"),
        ("[grid]\nseed = [1, 2]", "'seed' is set by the campaign's 'seeds'"),
        ("seeds = 0\n[grid]\nmu = [1]", "seeds=0 is invalid"),
        ("mu = 1", "unknown key 'mu'"),
        ("[grid\nmu = 1", "not valid TOML"),
        ("[[grid]]\nmu = [1]\n[[grid]]\ntol = [2.0]", "grid 2, point tol=2.0"),
    ],
)
def test_bad_campaigns_rejected_naming_the_problem(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(CampaignError, match=match):
        Campaign.from_toml(f)


def test_bad_campaign_rejected_before_anything_runs(tmp_path):
    out = tmp_path / "never"
    f = tmp_path / "bad.toml"
    f.write_text("[grid]\nmu = [0.1, 1]\nk_n = [0.1, -0.1]\n")
    for args in (["run", str(f)], ["run", "--grid", "muu=1,2"], ["run", "--grid", "mu=nan"]):
        r = subprocess.run([*APP, *args, "--out", str(out)], capture_output=True, text=True)
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("ensemble.py: error:"), r.stderr
        assert "k_n=-0.1" in lines[0] or "muu" in lines[0] or "mu=nan" in lines[0]
    assert not out.exists()  # no directory, no index, no pile


# --------------------------------------------------------------------------- execution
def test_campaign_gives_the_recordings_of_a_plain_loop(client, tmp_path):
    camp = _camp()
    res = ens.run_campaign(camp, tmp_path / "c", client=client, grow=fake_grow)
    assert res.ok and res.progress.done == 6
    loop = _plain_loop(camp, tmp_path / "loop", fake_grow)
    for name, path in loop.items():
        rec = res.index.tasks[name]
        assert rec.status == "done" and rec.attempts == 1 and rec.seconds is not None
        assert_same_recording(tmp_path / "c" / rec.recording, path)
    stored = json.loads((tmp_path / "c/index.json").read_text())
    assert {t["status"] for t in stored["tasks"]} == {"done"}


def test_killed_worker_resumes_to_the_uninterrupted_set(client, tmp_path):
    camp = _camp()
    res = ens.run_campaign(camp, tmp_path / "k", client=client, grow=die_once_fake())
    assert res.ok
    killed = [t for t in res.index.tasks.values() if t.seed == 1]
    assert killed and all(Path(tmp_path / "k" / (t.recording + ".died")).exists() for t in killed)
    # dask retried the task on a fresh worker; it continued from the checkpoint
    seen = [(t.name, t.attempts, t.resumed) for t in killed]
    assert all(t.attempts == 2 and t.resumed for t in killed), seen
    loop = _plain_loop(camp, tmp_path / "loop", fake_grow)
    for name, path in loop.items():
        assert_same_recording(tmp_path / "k" / res.index.tasks[name].recording, path)


def test_rerun_skips_done_and_resumes_partial(client, tmp_path):
    camp = _camp()
    root = tmp_path / "r"
    ens.run_campaign(camp, root, client=client, grow=fake_grow)
    tasks = camp.tasks()
    # one pile interrupted after 15 grains (checkpoint at 10), one never started
    partial, missing = root / tasks[0].recording, root / tasks[1].recording
    partial.unlink()
    missing.unlink()

    def stop(ev):
        if ev.n_done == 15:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        fake_grow(tasks[0].params, recording=partial, callback=stop)
    assert tp.load(partial).n == 10
    res = ens.run_campaign(None, root, client=client, grow=fake_grow)  # the stored campaign
    assert res.ok and res.progress.done_before == 4 and res.progress.finished_now == 2
    assert res.index.tasks[tasks[0].name].resumed
    assert not res.index.tasks[tasks[1].name].resumed
    loop = _plain_loop(camp, tmp_path / "loop", fake_grow)
    for name, path in loop.items():
        assert_same_recording(root / res.index.tasks[name].recording, path)


def test_failed_tasks_listed_with_their_error(client, tmp_path):
    camp = _camp()
    root = tmp_path / "f"
    res = ens.run_campaign(camp, root, client=client, grow=fail_for_seed)
    failed = res.failed
    assert len(failed) == 2 and not res.ok
    assert all("RuntimeError: engine exploded on seed 2" in e for e in failed.values())
    assert Index.load(root).counts()["failed"] == 2
    r = subprocess.run([*APP, "status", str(root)], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.count("FAILED") == 2 and "exploded" in r.stdout
    res = ens.run_campaign(None, root, client=client, grow=fake_grow)  # retried, now fine
    assert res.ok and res.progress.finished_now == 2


def test_status_on_disk_says_running_while_a_pile_grows(client, tmp_path):
    # `ensemble status` reads index.json from another process: a growing pile must be
    # 'running' there, not 'pending' until it ends
    camp = _camp(seeds=1, mus="1")
    root = tmp_path / "s"
    res = ens.run_campaign(camp, root, client=client, grow=note_status_mid_pile)
    assert res.ok
    (task,) = camp.tasks()
    assert (root / (task.recording + ".seen")).read_text() == "running"
    assert Index.load(root).tasks[task.name].status == "done"


def test_one_run_per_directory(tmp_path):
    with CampaignLock(tmp_path):
        assert CampaignLock.held(tmp_path)
        with pytest.raises(CampaignDirError, match="another process is running"):
            ens.run_campaign(_camp(), tmp_path, grow=fake_grow)
    assert not CampaignLock.held(tmp_path)


def test_unreachable_scheduler_errors_within_seconds(tmp_path):
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    import distributed  # noqa: F401  (imported now: its import is not the probe's time)

    t0 = time.monotonic()
    with pytest.raises(ens.SchedulerUnreachable, match=f"tcp://127.0.0.1:{port} within 2 s"):
        ens.connect(f"tcp://127.0.0.1:{port}", connect_timeout=2)
    # nothing listens: an answer at once; retrying until distributed's own 30 s connect
    # timeout would be past this however loaded the machine
    assert time.monotonic() - t0 < 20
    # the program: one line and exit 2 (an interpreter's start on a loaded machine is not
    # bounded here; tests/test_bad_input.py times the probes themselves)
    r = subprocess.run(
        [*APP, "run", "--grid", "n=10", "--out", str(tmp_path / "u")]
        + ["--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "2", "--quiet"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 2 and "no dask scheduler answered" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_live_view_renders():
    from rich.console import Console

    from taichipile.cli.ensemble import View

    view = View("campaign t")
    prog = ens.Progress(total=10, done=3, workers=2, where="LocalCluster")
    prog.running["p-s1"] = {"since": time.time() - 5, "worker": "w1", "n_done": 4, "n_total": 9}
    prog.failed["p-s2"] = "RuntimeError: boom"
    prog.finished_now, prog.cost_total, prog.cost_done = 3, 10.0, 3.0
    view.update(prog)
    con = Console(record=True, width=120)
    con.print(view)
    text = con.export_text()
    for s in ("3/10 done", "running 1", "pending 5", "failed 1", "piles/hour", "ETA", "4/9"):
        assert s in text, text
    assert "boom" in text


# --------------------------------------------------------------------------- aggregation
def test_accumulator_streaming_equals_numpy_and_merges():
    rng = np.random.default_rng(7)
    data = rng.normal(3.0, 2.0, (40, 5, 4)) * 10 ** rng.uniform(-3, 3, (1, 5, 4))
    data[rng.random(data.shape) < 0.2] = np.nan  # missing elements
    a, b, whole = ens.Accumulator(), ens.Accumulator(), ens.Accumulator()
    for k, x in enumerate(data):
        whole.add("f", x)
        whole.add("s", float(x[0, 0]) if np.isfinite(x[0, 0]) else 1.0)
        (a if k < 13 else b).add("f", x)
    mean = np.nanmean(data, axis=0)
    var = np.nanvar(data, axis=0, ddof=1)
    np.testing.assert_allclose(whole.mean("f"), mean, rtol=1e-12)
    np.testing.assert_allclose(whole.var("f"), var, rtol=1e-12)
    np.testing.assert_array_equal(whole.count("f"), np.sum(~np.isnan(data), axis=0))
    n = np.sum(~np.isnan(data), axis=0)
    np.testing.assert_allclose(whole.sem("f"), np.sqrt(var / n), rtol=1e-12)
    a.merge(b)  # Chan's parallel merge
    np.testing.assert_allclose(a.mean("f"), mean, rtol=1e-12)
    np.testing.assert_allclose(a.var("f"), var, rtol=1e-12)
    assert whole.mean("s").shape == ()
    with pytest.raises(ValueError, match="shape"):
        whole.add("f", np.zeros(3))
    with pytest.raises(ValueError, match="infinite"):
        whole.add_many({"s": 1.0, "f": np.full((5, 4), np.inf)})
    assert whole.count("s") == 40  # add_many is all or nothing


def test_accumulator_hdf5_round_trip(tmp_path):
    acc = ens.Accumulator()
    for x in ([1.0, np.nan], [2.0, 5.0], [4.0, 7.0]):
        acc.add("p", x)
    with h5py.File(tmp_path / "a.h5", "w") as h5:
        acc.save(h5.create_group("acc"))
    with h5py.File(tmp_path / "a.h5", "r") as h5:
        back = ens.Accumulator.load(h5["acc"])
    for f in ("mean", "var", "count"):
        np.testing.assert_array_equal(getattr(back, f)("p"), getattr(acc, f)("p"))
    assert back.var("p")[1] == pytest.approx(2.0)


def _offline_campaign(root: Path, camp: Campaign, grow_now: list[int]) -> list:
    """A campaign directory whose piles ``grow_now`` are grown in this process."""
    idx = Index.open(root, camp)
    idx.save()
    tasks = camp.tasks()
    for k in grow_now:
        path = root / tasks[k].recording
        path.parent.mkdir(parents=True, exist_ok=True)
        fake_grow(tasks[k].params, recording=path)
    return tasks


def test_streaming_aggregation_equals_all_piles_at_once(tmp_path):
    camp = _camp(n=40, seeds=5)
    root = tmp_path / "a"
    tasks = _offline_campaign(root, camp, grow_now=list(range(0, 10, 2)))
    rep = ens.aggregate(root)
    assert len(rep.added) == 5 and len(rep.pending) == 5 and not rep.skipped
    for k in range(1, 10, 2):
        fake_grow(tasks[k].params, recording=root / tasks[k].recording)
    rep = ens.aggregate(root)
    assert len(rep.added) == 5 and rep.already == 5 and not rep.pending  # only the new ones
    s = ens.Summary(rep.summary)
    assert sorted(s.included()) == sorted(t.name for t in tasks)
    for point in s.points:
        mine = [t for t in tasks if t.point == point.name]
        assert point.n_piles == len(mine) == 5
        measured = [ens.pile_measures(tp.load(root / t.recording)) for t in mine]
        for key in point.keys:
            stack = np.array([m[key] for m in measured], dtype=float)
            if key.startswith("grid/"):
                np.testing.assert_array_equal(point.grid(key[5:]), stack[0])
                continue
            scale = max(np.nanmax(np.abs(stack)), 1e-300)
            with warnings.catch_warnings():  # all-NaN columns: NaN, as the accumulator says
                warnings.simplefilter("ignore", RuntimeWarning)
                mean = np.nanmean(stack, axis=0)
                var = np.nanvar(stack, axis=0, ddof=1)
            np.testing.assert_allclose(point.mean(key), mean, rtol=1e-12, atol=1e-12 * scale)
            np.testing.assert_allclose(point.var(key), var, rtol=1e-12, atol=1e-12 * scale**2)
        stack = np.array([m["stress"] for m in measured])  # kept with covariances
        c = point.cov("stress")
        for iy, ix in ((0, c.shape[1] // 2), (1, c.shape[1] // 2 + 1)):
            np.testing.assert_allclose(
                c[iy, ix], np.cov(stack[:, iy, ix].T), rtol=1e-10, atol=1e-12 * scale**2
            )
        seeds = point.per_pile("seed")
        assert sorted(seeds.tolist()) == [0, 1, 2, 3, 4]
        # each pile's growth table, in the order the piles were added (over two runs), is
        # the analysis library's growth_table of its recording
        names = point.per_pile("name").tolist()
        tables = point.growth_tables()
        assert len(tables) == len(names) == 5
        for name, got in zip(names, tables):
            t = next(t for t in mine if t.name == name)
            want = growth_table(tp.load(root / t.recording))
            assert len(want) >= 3
            np.testing.assert_allclose(got, want, rtol=1e-12)
        tan = point.per_pile("tan_phi")
        np.testing.assert_allclose(point.mean("tan_phi"), tan.mean(), rtol=1e-12)
    assert s.select(mu=0.1)[0].params.model.mu == 0.1


def test_a_summary_without_per_pile_growth_tables_loads_and_is_never_half_extended(tmp_path):
    """A summary made before the growth tables were kept (their datasets removed here)
    reads as 'no tables'; extending it with new piles never stores tables for the new
    piles only (the per-pile arrays would no longer line up with piles/name)."""
    camp = _camp(n=40, seeds=4, mus="1")
    root = tmp_path / "old"
    tasks = _offline_campaign(root, camp, grow_now=[0, 1])
    ens.aggregate(root)
    with h5py.File(root / "summary.h5", "r+") as h5:
        for g in h5["points"].values():
            del g["piles/roughness_L"], g["piles/roughness_W"]
    (pt,) = ens.Summary(root / "summary.h5").points
    assert pt.growth_tables() is None and pt.n_piles == 2
    assert np.isfinite(pt.roughness()["W"]).any()  # the means are still there
    with pytest.raises(KeyError, match="not kept per pile"):
        pt.per_pile("roughness_L")
    for k in (2, 3):
        fake_grow(tasks[k].params, recording=root / tasks[k].recording)
    rep = ens.aggregate(root)
    assert len(rep.added) == 2 and rep.already == 2
    (pt,) = ens.Summary(root / "summary.h5").points
    assert pt.n_piles == 4 and pt.growth_tables() is None
    ens.aggregate(root, rebuild=True)  # measured again from the recordings: all kept
    (pt,) = ens.Summary(root / "summary.h5").points
    assert len(pt.growth_tables()) == 4


def test_summary_fields_equal_the_analysis_over_all_piles(tmp_path):
    from taichipile import analysis as an
    from taichipile.ensemble.measures import stress_grid

    camp = _camp(n=40, seeds=6, mus="1")
    root = tmp_path / "f"
    tasks = _offline_campaign(root, camp, grow_now=list(range(6)))
    ens.aggregate(root)
    (pt,) = ens.Summary(root / "summary.h5").points
    piles = [tp.load(root / t.recording) for t in tasks]
    sf = an.stress_field(piles, grid=stress_grid(piles[0].params))
    mine = pt.stress()
    for k in ("sxx", "sxz", "szz", "P", "R", "psi", "Y", "coverage", "z"):
        np.testing.assert_allclose(mine[k], getattr(sf, k), rtol=1e-10, atol=1e-14, err_msg=k)
    assert mine["phi"] == pytest.approx(sf.phi, rel=1e-12)
    assert mine["density"] == pytest.approx(sf.density, rel=1e-12)
    # linear components: standard error = the jackknife exactly; non-linear: to first order
    for k in ("sxx", "szz", "P"):
        np.testing.assert_allclose(mine[k + "_err"], getattr(sf, k + "_err"), rtol=1e-8, atol=1e-14)
    ok = sf.coverage > 0.5
    for k in ("R", "psi"):
        a, b = mine[k + "_err"][ok], getattr(sf, k + "_err")[ok]
        good = np.isfinite(a) & np.isfinite(b) & (b > 0)
        assert good.sum() > 10 and np.median(np.abs(np.log(a[good] / b[good]))) < 0.2, k
    fold = pt.stress(folded=True)
    sff = sf.folded()
    nx = len(sf.x) // 2
    for k in ("sxx", "sxz", "szz", "psi", "coverage"):
        np.testing.assert_allclose(fold[k], getattr(sff, k)[:, nx:], rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(fold["sxx_err"], sff.sxx_err[:, nx:], rtol=1e-8, atol=1e-14)
    # base pressure and its folded profile, on the cells both have
    bp = an.base_pressure(piles)
    b = pt.base_pressure()
    at = np.searchsorted(b["x"], bp.x)
    np.testing.assert_allclose(b["p"][at], bp.p, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(b["err"][at], bp.err, rtol=1e-10, atol=1e-15)
    assert np.all(b["p"][np.setdiff1d(np.arange(len(b["x"])), at)] == 0)
    xf, pf, ef = bp.folded()
    bf = pt.base_pressure(folded=True)
    np.testing.assert_allclose(bf["p"][: len(xf)], pf, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(bf["err"][: len(xf)], ef, rtol=1e-10, atol=1e-15)
    xs, ps, es = an.base_pressure(piles, method="cell_sum").folded()
    bs = pt.base_pressure(folded=True, method="cell_sum")
    np.testing.assert_allclose(bs["p"][: len(xs)], ps, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(bs["err"][: len(xs)], es, rtol=1e-10, atol=1e-15)
    counts = an.base_pressure(piles).counts
    c = counts.shape[1] // 2
    folded_counts = 0.5 * (counts[:, c:] + counts[:, c::-1]).mean(axis=0)
    np.testing.assert_allclose(pt.mean("floor_counts_folded")[: len(xs)], folded_counts)
    # the size-matched small-grain profile: per pile folded, NaN cells left out
    per = []
    for pile in piles:
        one = an.base_pressure(pile, grains="small")
        xo, po, _ = one.folded()
        row = np.full(len(bs["x"]), np.nan)
        row[np.rint(xo / 4).astype(int)] = po
        per.append(row)
    per = np.array(per)
    sm = pt.base_pressure(folded=True, method="small")
    ok = np.isfinite(per).any(axis=0)
    assert ok.sum() > 3
    np.testing.assert_allclose(sm["p"][ok], np.nanmean(per[:, ok], axis=0), rtol=1e-12)
    np.testing.assert_array_equal(sm["count"], np.isfinite(per).sum(axis=0))
    # centre_small: the centre cell's floor grains that are small, counted directly
    from taichipile.analysis._util import is_large, pile_cluster

    fracs = []
    for pile in piles:
        held = np.unique(pile.floor.i)
        held = held[pile_cluster(pile)[held]]
        centre = held[np.abs(pile.x[held, 0]) < 2.0]
        fracs.append(np.mean(~is_large(pile)[centre]) if len(centre) else np.nan)
    assert pt.mean("centre_small") == pytest.approx(np.nanmean(fracs), rel=1e-12)
    with pytest.raises(ValueError, match="method='sum'"):
        pt.base_pressure(method="sum")
    # roughness: W(n), its error and L(n) on the states the analysis fits
    rg = an.roughness(piles)
    mr = pt.roughness()
    at = np.searchsorted(mr["n"], rg.n)
    np.testing.assert_allclose(mr["W"][at], rg.W, rtol=1e-12)
    np.testing.assert_allclose(mr["L"][at], rg.L, rtol=1e-12)
    np.testing.assert_allclose(mr["W_err"][at], rg.W_err, rtol=1e-10)
    np.testing.assert_array_equal(mr["count"][at], rg.count)
    rep = an.angle_of_repose(piles)
    assert pt.mean("tan_phi") == pytest.approx(np.mean([r.tan for r in rep.per_pile]), rel=1e-12)
    assert pt.mean("phi") == pytest.approx(rep.value, rel=1e-12)
    assert pt.sem("phi") == pytest.approx(rep.err, rel=1e-10)


def test_corrupted_recording_reported_and_skipped(tmp_path):
    camp = _camp(n=30, seeds=3, mus="1")
    root = tmp_path / "c"
    tasks = _offline_campaign(root, camp, grow_now=[0, 1, 2])
    bad = root / tasks[1].recording
    raw = bad.read_bytes()
    bad.write_bytes(raw[: len(raw) // 3])  # truncated
    r = subprocess.run([*APP, "aggregate", str(root), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 1 and f"SKIPPED {tasks[1].name}" in r.stderr, r.stderr
    assert "1 skipped" in r.stdout
    s = ens.Summary(root / "summary.h5")
    (point,) = s.points
    assert point.n_piles == 2 and tasks[1].name not in point.per_pile("name")
    assert np.all(point.count("base_pressure") <= 2) and point.count("tan_phi") == 2
    assert tasks[1].name in s.skipped
    good = [ens.pile_measures(tp.load(root / tasks[k].recording))["tan_phi"] for k in (0, 2)]
    np.testing.assert_allclose(point.mean("tan_phi"), np.mean(good), rtol=1e-12)
    # regrown, it is added next time
    bad.unlink()
    fake_grow(tasks[1].params, recording=bad)
    rep = ens.aggregate(root)
    assert rep.added == [tasks[1].name] and rep.already == 2 and not rep.skipped


def test_unmeasurable_pile_skipped_and_other_measures_rebuild(tmp_path):
    camp = _camp(n=30, seeds=2, mus="1")
    root = tmp_path / "m"
    tasks = _offline_campaign(root, camp, grow_now=[0, 1])

    def picky(pile):
        if pile.params.growth.seed == 1:
            raise ens.MeasureError("too small for this")
        return {"h": float(pile.x[:, 1].max())}

    rep = ens.aggregate(root, measures=picky)
    assert rep.rebuilt is False and list(rep.skipped) == [tasks[1].name]
    assert "MeasureError: too small for this" in rep.skipped[tasks[1].name]
    rep = ens.aggregate(root)  # the default measures: another id, rebuilt from scratch
    assert rep.rebuilt and len(rep.added) == 2


def test_recording_of_other_parameters_is_skipped(tmp_path):
    camp = _camp(n=30, seeds=2, mus="1")
    root = tmp_path / "o"
    tasks = _offline_campaign(root, camp, grow_now=[0])
    fake_grow(tasks[0].params.replace(mu=0.5), recording=root / tasks[1].recording)
    rep = ens.aggregate(root)
    assert rep.added == [tasks[0].name] and "not those its name" in rep.skipped[tasks[1].name]


def test_index_survives_unknown_fields_and_refresh(tmp_path):
    camp = _camp(n=20, seeds=1, mus="1")
    tasks = _offline_campaign(tmp_path, camp, grow_now=[0])
    idx = Index.load(tmp_path)
    idx.tasks[tasks[0].name].status = "running"  # left by a killed client
    idx.refresh()
    assert idx.tasks[tasks[0].name].status == "done"
    data = json.loads((tmp_path / "index.json").read_text())
    data["tasks"][0]["future_field"] = 1
    (tmp_path / "index.json").write_text(json.dumps(data))
    assert isinstance(Index.load(tmp_path).tasks[tasks[0].name], TaskRecord)


# --------------------------------------------------------------------------- real piles
@engine
def test_real_piles_campaign_equals_plain_loop_and_survives_a_kill(client, tmp_path):
    from taichipile.growth import grow

    camp = Campaign.from_cli(["mu=0.5,1", "n=14"], seeds=2, base=["checkpoint_every=5"])
    loop = _plain_loop(camp, tmp_path / "loop", grow)
    res = ens.run_campaign(camp, tmp_path / "c", client=client)
    assert res.ok, res.failed
    killed = ens.run_campaign(camp, tmp_path / "k", client=client, grow=die_once_real())
    assert killed.ok, killed.failed
    assert all(t.attempts == 2 and t.resumed for t in killed.index.tasks.values() if t.seed == 1)
    for name, path in loop.items():
        assert_same_recording(tmp_path / "c" / res.index.tasks[name].recording, path)
        assert_same_recording(tmp_path / "k" / killed.index.tasks[name].recording, path)
    assert {t.arch for t in res.index.tasks.values()} <= {"x64", "arm64"}
    assert {t.threads for t in res.index.tasks.values()} == {1}  # one Taichi thread per worker


@engine
def test_app_ctrl_c_keeps_checkpoints_and_says_how_to_resume(tmp_path):
    import signal

    out = tmp_path / "i"
    cmd = [*APP, "run", "--grid", "n=900", "--seeds", "2", "--set", "checkpoint_every=20"]
    proc = subprocess.Popen(
        [*cmd, "--out", str(out), "--workers", "2", "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 400  # two Taichi starts and 20 grains, on a loaded machine
    while not list((out / "piles").glob("*.h5")):  # a first checkpoint
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        assert time.monotonic() < deadline, "no checkpoint within 400 s"
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)  # seconds when idle; a hang fails here
    assert proc.returncode == 130 and "resume with" in err
    idx = Index.load(out)
    assert {t.status for t in idx.tasks.values()} == {"pending"}
    kept = [t for t in idx.tasks.values() if t.n_done]
    assert kept and all(t.n_done % 20 == 0 and t.n_done < 900 for t in kept)
    assert not CampaignLock.held(out)


def test_unreadable_recording_fails_its_pile_with_the_reason(client, tmp_path):
    camp = _camp(n=20, seeds=2, mus="1")
    root = tmp_path / "u"
    ens.run_campaign(camp, root, client=client, grow=fake_grow)
    bad = root / camp.tasks()[0].recording
    bad.write_bytes(b"not hdf5 at all")
    res = ens.run_campaign(None, root, client=client, grow=fake_grow)
    (err,) = res.failed.values()
    assert "RecordingError" in err and "not a readable HDF5 file" in err
    assert bad.read_bytes() == b"not hdf5 at all"  # left for a person to look at
