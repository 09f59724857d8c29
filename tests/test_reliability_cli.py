"""Issue 26, sections 3 and 4: inputs that gave a traceback, a wrong exit status or a silently
wrong result. Each CLI case of the table ends in one line naming the problem and exit 2;
then the cases that are not refusals (a corrupt snapshot is an error in the analyses, two
tasks cannot count one recording twice, concurrent aggregations, a SIGTERM after the work,
theory at the corner of its ranges)."""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
REC = ROOT / "recordings" / "reference_n300_mu1.h5"


def _copy(tmp: Path, name: str, edit) -> Path:
    path = tmp / name
    shutil.copyfile(REC, path)
    with h5py.File(path, "r+") as h5:
        edit(h5)
    return path


def _nan_in_snapshot(h5) -> None:
    h5["particles/grains/position/value"][2, 10, 0] = np.nan  # a present grain of snapshot 2


def _without_relax(h5) -> None:
    data = json.loads(h5["parameters"].attrs["json"])
    del data["relax"]
    h5["parameters"].attrs["json"] = json.dumps(data)


def _campaign(root: Path, seeds: str = "1", edit=None) -> Path:
    from taichipile.ensemble.campaign import Campaign
    from taichipile.ensemble.index import Index

    Index.open(root, Campaign.from_cli(["mu=1", "n=40"], seeds)).save()
    if edit is not None:
        index = root / "index.json"
        data = json.loads(index.read_text())
        edit(data["tasks"])
        index.write_text(json.dumps(data))
    return root


def _set_mu(tasks) -> None:
    tasks[0]["overrides"]["mu"] = -5


def _same_recording(tasks) -> None:
    tasks[1]["recording"] = tasks[0]["recording"]


def _address_space(kib: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (kib * 1024, kib * 1024))

    return apply


def _table(tmp: Path) -> dict[str, tuple[str, list[str], dict]]:
    """name -> (program, arguments, options: env, preexec). Each must be one line, exit 2."""
    corrupt = _copy(tmp, "corrupt.h5", _nan_in_snapshot)
    no_relax = _copy(tmp, "no_relax.h5", _without_relax)
    bad_mu = _campaign(tmp / "bad_mu", edit=_set_mu)
    twice = _campaign(tmp / "twice", seeds="2", edit=_same_recording)
    grow = ["--quiet", "--no-render", "--n", "30"]
    long_name = tmp / ("a" * 248 + ".h5")
    past_path_max = tmp.joinpath(*["b" * 200] * 21, "x.h5")
    return {
        "bench lammps, venv relative to the checkout": (
            "bench.py",
            ["lammps", "--n", "5", "--limit", "0.001", "--quiet", "--results", str(tmp / "bl")],
            {},
        ),
        "bench memory, limit 0.001 s": (
            "bench.py",
            ["memory", "--n", "5", "--limit", "0.001", "--quiet", "--results", str(tmp / "bm")],
            {},
        ),
        "export, a corrupt snapshot": (
            "export.py",
            [str(corrupt), "--format", "extxyz", "--out", str(tmp / "c.xyz")],
            {},
        ),
        "ensemble run, index override mu -5": (
            "ensemble.py",
            ["run", "--out", str(bad_mu), "--quiet"],
            {},
        ),
        "ensemble aggregate, two tasks on one recording": (
            "ensemble.py",
            ["aggregate", str(twice), "--quiet"],
            {},
        ),
        "grow arch vulkan": (
            "grow.py",
            [*grow, "--arch", "vulkan", "--out", str(tmp / "v.h5")],
            {},
        ),
        "grow resume, relax group deleted": ("grow.py", ["--resume", "--out", str(no_relax)], {}),
        "grow author 70000 characters": (
            "grow.py",
            [*grow, "--out", str(tmp / "au.h5")],
            {"env": {"TAICHIPILE_AUTHOR": "x" * 70000}},
        ),
        "grow author not UTF-8": (
            "grow.py",
            [*grow, "--out", str(tmp / "au8.h5")],
            {"env": {"TAICHIPILE_AUTHOR": b"caf\xe9"}},
        ),
        "ensemble run author 70000 characters": (
            "ensemble.py",
            ["run", "--grid", "mu=1", "--out", str(tmp / "au_c"), "--quiet"],
            {"env": {"TAICHIPILE_AUTHOR": "x" * 70000}},
        ),
        "grow out 251 characters": ("grow.py", [*grow, "--out", str(long_name)], {}),
        "grow out past PATH_MAX": ("grow.py", [*grow, "--out", str(past_path_max)], {}),
        "grow ulimit -v 800000, n 300": (
            "grow.py",
            ["--quiet", "--no-render", "--n", "300", "--out", str(tmp / "m1.h5")],
            {"preexec": _address_space(800_000)},
        ),
        "grow ulimit -v 2500000, n 2000000": (
            "grow.py",
            ["--quiet", "--no-render", "--n", "2000000", "--out", str(tmp / "m2.h5")],
            {"preexec": _address_space(2_500_000)},
        ),
    }


EXPECT = {
    "bench lammps, venv relative to the checkout": "--lammps-venv",
    "bench memory, limit 0.001 s": "--limit 0.001: the child run",
    "export, a corrupt snapshot": "snapshot 2",
    "ensemble run, index override mu -5": "mu=-5 is out of range",
    "ensemble aggregate, two tasks on one recording": "both name the recording",
    "grow arch vulkan": "arch='vulkan' is not supported",
    "grow resume, relax group deleted": "no 'relax' group",
    "grow author 70000 characters": "TAICHIPILE_AUTHOR='xxxx",
    "grow author not UTF-8": "TAICHIPILE_AUTHOR='caf",
    "ensemble run author 70000 characters": "is 70000 bytes long",
    "grow out 251 characters": "at most 250 are allowed",
    "grow out past PATH_MAX": "the system allows at most 4095",
    "grow ulimit -v 800000, n 300": "(ulimit -v) leaves",
    "grow ulimit -v 2500000, n 2000000": "(ulimit -v) leaves",
}


def _run(program: str, args: list[str], opts: dict, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "ENABLE_TAICHI_HEADER_PRINT": "0", **opts.get("env", {})}
    return subprocess.run(
        [sys.executable, str(ROOT / "apps" / program), *args],
        cwd=cwd,
        capture_output=True,
        timeout=600,  # a hang fails the case; nothing here is timed
        env=env,
        preexec_fn=opts.get("preexec"),
    )


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rel")
    (tmp / "cwd").mkdir()  # no ../lammps-venv beside it
    table = _table(tmp)
    with ThreadPoolExecutor(2) as pool:
        futures = {k: pool.submit(_run, *case, tmp / "cwd") for k, case in table.items()}
        return {k: f.result() for k, f in futures.items()}, tmp


def _case_names() -> list[str]:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        return list(_table(Path(d)))


@pytest.mark.parametrize("case", _case_names())
def test_case_is_one_line_and_exit_2(outcomes, case):
    results, _ = outcomes
    p = results[case]
    err = p.stderr.decode("utf-8", "replace")
    lines = [line for line in err.strip().splitlines() if not line.startswith("[Taichi]")]
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in err, (
        p.returncode,
        err[-2000:],
    )
    assert ": error: " in lines[0] and EXPECT[case] in lines[0], lines[0][:2000]


def test_refused_runs_wrote_nothing(outcomes):
    _, tmp = outcomes
    for name in ("v.h5", "au.h5", "au8.h5", "m1.h5", "m2.h5", "c.xyz"):
        assert not (tmp / name).exists(), name
    assert not (tmp / "au_c").exists()


# ------------------------------------------------------------ section 3: wrong results
def test_a_corrupt_snapshot_is_an_error_in_roughness_never_a_skip(tmp_path):
    import taichipile as tp
    from taichipile import analysis as an
    from taichipile.recording import RecordingError

    path = _copy(tmp_path, "corrupt.h5", _nan_in_snapshot)
    with pytest.raises(RecordingError, match="snapshot 2"):
        an.roughness(tp.load(path))
    p = subprocess.run(
        [sys.executable, str(ROOT / "apps" / "render.py"), str(path), "--scene", "roughness"]
        + ["--out", str(tmp_path / "r.png")],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 2 and "snapshot 2" in p.stderr, p.stderr[-2000:]
    assert not (tmp_path / "r.png").exists()


def test_a_recording_missing_a_parameter_group_or_parameter_is_refused(tmp_path):
    import taichipile as tp
    from taichipile.recording import RecordingError

    with pytest.raises(RecordingError, match="no 'relax' group"):
        tp.load(_copy(tmp_path, "a.h5", _without_relax))

    def without_mu(h5):
        data = json.loads(h5["parameters"].attrs["json"])
        del data["model"]["mu"]
        h5["parameters"].attrs["json"] = json.dumps(data)

    with pytest.raises(RecordingError, match="'model' parameters lack mu"):
        tp.load(_copy(tmp_path, "b.h5", without_mu))

    def without_seat_iter(h5):  # added after recordings were made: its legacy value, 0
        data = json.loads(h5["parameters"].attrs["json"])
        del data["relax"]["seat_iter"]
        h5["parameters"].attrs["json"] = json.dumps(data)

    assert tp.load(_copy(tmp_path, "c.h5", without_seat_iter)).params.relax.seat_iter == 0


def test_a_task_whose_recording_has_another_seed_is_skipped(tmp_path):
    from ensemble_fakes import fake_grow

    from taichipile.ensemble.aggregate import aggregate
    from taichipile.ensemble.index import Index

    root = _campaign(tmp_path / "c", seeds="2")
    idx = Index.load(root)
    a, b = sorted(idx.tasks)
    fake_grow(idx.tasks[a].task.params, recording=idx.recording_path(a))
    shutil.copyfile(idx.recording_path(a), idx.recording_path(b))  # b holds a's pile
    rep = aggregate(root)
    assert rep.added == [a] and "grown with seed" in rep.skipped[b], rep.skipped


def test_the_author_is_checked_before_the_growth(monkeypatch, tmp_path):
    import taichipile as tp

    monkeypatch.setenv("TAICHIPILE_AUTHOR", "x" * 70000)
    with pytest.raises(ValueError, match="TAICHIPILE_AUTHOR="):
        tp.grow(n=5, recording=tmp_path / "a.h5")
    assert not (tmp_path / "a.h5").exists()


# ------------------------------------------------------------------ section 4: the rest
def test_theory_at_huge_N_and_tiny_phi_is_answered():
    p = subprocess.run(
        [sys.executable, str(ROOT / "apps" / "theory.py"), "--N", "1e15", "--phi", "1e-6"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr[-2000:]
    assert "critical phi" in p.stdout


def test_concurrent_rebuilds_of_one_summary_all_succeed(tmp_path):
    from ensemble_fakes import fake_grow

    from taichipile.ensemble.aggregate import Summary
    from taichipile.ensemble.index import Index

    root = _campaign(tmp_path / "c", seeds="3")
    idx = Index.load(root)
    for name in idx.tasks:
        fake_grow(idx.tasks[name].task.params, recording=idx.recording_path(name))
    cmd = [sys.executable, str(ROOT / "apps" / "ensemble.py"), "aggregate", str(root)]
    procs = [
        subprocess.Popen([*cmd, "--rebuild", "--quiet"], stderr=subprocess.PIPE, text=True)
        for _ in range(3)
    ]
    errors = [p.communicate(timeout=600)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], errors
    assert sorted(Summary(root / "summary.h5").included()) == sorted(idx.tasks)
    assert not [p for p in root.iterdir() if p.name.endswith(".tmp")]


def test_a_sigterm_after_the_work_is_done_changes_nothing(tmp_path):
    # the window after rendering, and the interpreter's shutdown, where Python has put
    # SIGTERM's default action back: the finished run must still exit 0
    out = tmp_path / "g.h5"
    code = (
        "import os, signal, sys\n"
        "from taichipile.cli.grow import main\n"
        f"rc = main(['--quiet', '--no-render', '--n', '5', '--out', {str(out)!r}])\n"
        "os.kill(os.getpid(), signal.SIGTERM)\n"
        "sys.exit(rc)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0 and "Traceback" not in p.stderr, (p.returncode, p.stderr[-2000:])
    assert p.returncode != 128 + signal.SIGTERM
