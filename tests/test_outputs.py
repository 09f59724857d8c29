"""Where results go: one run per recording (a lock that a killed run does not leave
stuck), unusable paths refused before any work, a failed final write keeps the pile,
and saving never replaces a recording by mistake."""

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import taichipile as tp
from taichipile.outputs import OutputPathError, RecordingBusyError, RecordingLock
from taichipile.recording import RecordingWriteError

ROOT = Path(__file__).resolve().parents[1]
GROW = [sys.executable, str(ROOT / "apps/grow.py"), "--quiet", "--no-render"]
HOLD = (
    "import sys, time; from taichipile.outputs import RecordingLock; "
    "RecordingLock(sys.argv[1]).acquire(); print('held', flush=True); time.sleep(300)"
)


def wait_for(path: Path, seconds: float = 120.0) -> None:
    deadline = time.time() + seconds
    while not path.exists():
        assert time.time() < deadline, f"{path} never appeared"
        time.sleep(0.1)


@pytest.fixture
def holder(tmp_path):
    """Another process holding the lock of tmp_path/'held.h5' until it is killed."""
    path = tmp_path / "held.h5"
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(path)], cwd=ROOT, stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "held"
    yield path, proc
    proc.kill()
    proc.wait()


def test_second_grow_run_on_one_out_is_refused_and_kill_9_leaves_no_stuck_lock(tmp_path):
    out = tmp_path / "one.h5"
    cmd = GROW + ["--n", "2000", "--checkpoint-every", "5", "--out", str(out)]
    first = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        wait_for(out)  # its first checkpoint: the first run is growing, holding the lock
        second = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert second.returncode == 2, second.stderr
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and "in use by another run" in lines[0]
        assert f"pid {first.pid}" in lines[0] and first.poll() is None
    finally:
        os.kill(first.pid, signal.SIGKILL)
        first.wait()
    # the kernel dropped the killed run's lock: the recording is free again at once
    with RecordingLock(out):
        pass
    assert not Path(str(out) + ".lock").exists()


def test_api_run_and_save_refused_while_another_process_holds_the_recording(holder):
    path, proc = holder
    calls = []
    with pytest.raises(RecordingBusyError, match=f"in use by another run .pid {proc.pid}"):
        tp.grow(n=3, seed=1, recording=path, callback=calls.append)
    assert calls == [] and not path.exists()  # refused before any grain
    pile = tp.grow(n=3, seed=1)
    with pytest.raises(RecordingBusyError, match="path="):
        pile.save(path)
    proc.send_signal(signal.SIGKILL)  # killed while holding the lock
    proc.wait()
    grown = tp.grow(n=3, seed=1, recording=path)
    np.testing.assert_array_equal(tp.load(path).x, grown.x)
    assert not Path(str(path) + ".lock").exists()


def test_unusable_recording_paths_are_refused_before_any_grain(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    bad = {
        blocker / "x.h5": f"{blocker} is a file, not a directory",
        blocker / "deeper" / "x.h5": f"{blocker} is a file, not a directory",
        tmp_path: "is a folder",
    }
    if Path("/proc/self").is_dir():  # a folder that cannot be made, even by root
        bad[Path("/proc/taichipile-nowhere/x.h5")] = "cannot be created"
    for path, why in bad.items():
        calls = []
        with pytest.raises(OutputPathError, match=re.escape(why)):
            tp.grow(n=2, recording=path, callback=calls.append)
        assert calls == [], path


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder_is_refused_before_any_grain(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(OutputPathError, match="no file can be created"):
            tp.grow(n=2, recording=ro / "x.h5")
    finally:
        ro.chmod(0o700)


def test_grow_app_refuses_an_out_under_a_file_in_one_line(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    done = subprocess.run(
        GROW + ["--n", "5", "--out", str(blocker / "x.h5")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert f"--out {blocker / 'x.h5'}" in lines[0] and "is a file, not a directory" in lines[0]


def test_failed_final_write_keeps_the_pile_and_says_where(tmp_path):
    folder = tmp_path / "d"

    def break_folder_at_the_end(ev):
        if ev.n_done == ev.n_total:  # the folder is replaced by a file before the write
            shutil.rmtree(folder)
            folder.write_text("")

    with pytest.raises(RecordingWriteError, match="could not be written") as err:
        tp.grow(n=6, seed=2, recording=folder / "x.h5", callback=break_folder_at_the_end)
    kept = Path(re.search(r"kept in (\S+\.h5)", str(err.value)).group(1))
    try:
        pile = tp.load(kept)
        assert pile.complete and pile.n == 6
        np.testing.assert_array_equal(pile.x, tp.grow(n=6, seed=2).x)
    finally:
        kept.unlink()


def test_save_refuses_an_existing_recording_unless_overwrite(tmp_path):
    first, second = tp.grow(n=3, seed=1), tp.grow(n=4, seed=2)
    path = first.save(tmp_path / "p.h5")
    with pytest.raises(FileExistsError, match="overwrite=True"):
        second.save(path)
    assert tp.load(path).n == 3  # untouched
    second.save(path, overwrite=True)
    assert tp.load(path).n == 4


def grow_app():
    from taichipile.cli import grow

    return grow


def test_interrupted_grow_app_says_what_its_recording_really_holds(tmp_path, monkeypatch, capsys):
    app, real_grow = grow_app(), tp.grow
    argv = ["--quiet", "--no-render", "--n", "20", "--seed", "1"]

    def before_any_grain(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(tp, "grow", before_any_grain)
    assert app.main(argv + ["--out", str(tmp_path / "a.h5")]) == 130
    said = capsys.readouterr().err
    assert "nothing was written" in said and "every finished grain" not in said
    assert not (tmp_path / "a.h5").exists()

    def after_seven(*args, callback=None, **kwargs):
        def stop(ev):
            callback(ev)  # the program's own (the growth log)
            if ev.n_done == 7:
                raise KeyboardInterrupt

        return real_grow(*args, callback=stop, **kwargs)

    monkeypatch.setattr(tp, "grow", after_seven)
    assert app.main(argv + ["--out", str(tmp_path / "b.h5")]) == 130
    said = " ".join(capsys.readouterr().err.split())
    assert "the 7 finished grains are in" in said and tp.load(tmp_path / "b.h5").n == 7
    assert "taichipile grow --out" in said and "--resume" in said
    assert (tmp_path / "b.h5.log").read_text().startswith("# grains")  # written beside it


def test_grow_app_keeps_going_when_an_image_cannot_be_written(tmp_path, capsys):
    out = tmp_path / "img.h5"
    (tmp_path / "img_pile.png").mkdir()  # where the pile image should go: a folder
    assert grow_app().main(["--quiet", "--n", "20", "--seed", "1", "--out", str(out)]) == 0
    said = " ".join(capsys.readouterr().err.split())
    assert f"could not write the pile image {tmp_path / 'img_pile.png'}" in said
    assert tp.load(out).complete and (tmp_path / "img_chains.png").is_file()
