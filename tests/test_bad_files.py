"""Bad files are refused with one error naming the file and the problem, never
half-read: hostile recordings (edited from a real one with h5py), campaign indexes and
summaries; an aggregation reports and skips a bad pile instead of averaging it in."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

import taichipile as tp
from taichipile import ensemble as ens
from taichipile.ensemble.campaign import Campaign
from taichipile.ensemble.index import CampaignDirError, Index
from taichipile.recording import RecordingError

ROOT = Path(__file__).resolve().parents[1]
ENSEMBLE = [sys.executable, str(ROOT / "apps/ensemble.py")]
GROW = [sys.executable, str(ROOT / "apps/grow.py")]
RENDER = [sys.executable, str(ROOT / "apps/render.py")]


def one_line_exit_2(r: subprocess.CompletedProcess, *words: str) -> None:
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr and all(w in lines[0] for w in words), lines[0]


def campaign_dir(root: Path) -> Path:
    camp = Campaign.from_cli(["mu=1", "n=20"], seeds=2, base=["snapshot_every=5"])
    Index.open(root, camp).save()
    return root / "index.json"


def edit_index(path: Path, edit) -> None:
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))


@pytest.mark.parametrize(
    "recording", ["../outside.h5", "/tmp/taichipile-outside.h5", "piles/../../outside.h5", ""]
)
def test_index_recording_paths_that_leave_the_campaign_are_refused(tmp_path, recording):
    index = campaign_dir(tmp_path / "c")
    edit_index(index, lambda d: d["tasks"][0].update(recording=recording))
    with pytest.raises(CampaignDirError, match=f"{index}.*leaves the campaign directory"):
        Index.load(index.parent)


def test_ensemble_run_refuses_an_index_whose_recording_leaves_the_campaign(tmp_path):
    index = campaign_dir(tmp_path / "c")
    edit_index(index, lambda d: d["tasks"][0].update(recording="../escaped.h5"))
    r = subprocess.run(
        [*ENSEMBLE, "run", "--out", str(index.parent), "--quiet", "--workers", "1"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    one_line_exit_2(r, str(index), "leaves the campaign directory")
    assert not (tmp_path / "escaped.h5").exists()


@pytest.mark.parametrize(
    "text, why",
    [
        ("[]", "a JSON object expected"),
        ("[" * 100000 + "]" * 100000, "recursion"),
        ('{"schema": "taichipile-campaign/1", "tasks": {}}', "'tasks' a list"),
        ('{"schema": "taichipile-campaign/1", "tasks": [7]}', "a task must be a JSON object"),
    ],
)
def test_malformed_index_is_one_error_naming_the_file(tmp_path, text, why):
    index = campaign_dir(tmp_path / "c")
    index.write_text(text)
    with pytest.raises(CampaignDirError, match=why) as err:
        Index.load(index.parent)
    assert str(index) in str(err.value) and "\n" not in str(err.value)


def test_index_task_of_wrong_types_is_refused(tmp_path):
    index = campaign_dir(tmp_path / "c")
    edit_index(index, lambda d: d["tasks"][1].update(seed="3"))
    with pytest.raises(CampaignDirError, match="'seed' must be an integer"):
        Index.load(index.parent)
    r = subprocess.run(
        [*ENSEMBLE, "aggregate", str(index.parent), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    one_line_exit_2(r, str(index), "'seed'")


# --------------------------------------------------------------------------- recordings
REFERENCE = ROOT / "recordings/reference_n300_mu1.h5"


SCHEMA1 = ROOT / "tests/data/recording_schema1.h5"  # the layout before H5MD's elements


def hostile(tmp_path: Path, edit, name: str = "hostile.h5", source: Path = REFERENCE) -> Path:
    """A copy of the committed reference recording (or ``source``), edited with h5py."""
    path = tmp_path / name
    shutil.copyfile(source, path)
    with h5py.File(path, "r+") as h5:
        edit(h5)
    return path


def set_params(**changes):
    def edit(h5):
        data = json.loads(h5["parameters"].attrs["json"])
        for k, v in changes.items():
            group = next(g for g in data if k in data[g])
            data[group][k] = v
        h5["parameters"].attrs["json"] = json.dumps(data)

    return edit


def replace(name, data=None, **kwargs):
    def edit(h5):
        del h5[name]
        h5.create_dataset(name, data=data, **kwargs)

    return edit


def set_attr(where, name, value):
    def edit(h5):
        h5[where].attrs[name] = value

    return edit


def set_values(name, index, value):
    def edit(h5):
        h5[name][index] = value

    return edit


def both(*edits):
    def edit(h5):
        for e in edits:
            e(h5)

    return edit


HOSTILE = {
    "params-not-groups": (set_attr("parameters", "json", '{"growth": 5}'), "parameter groups"),
    "params-list": (set_attr("parameters", "json", "[]"), "parameter groups"),
    "params-deep": (set_attr("parameters", "json", "[" * 100000 + "]" * 100000), "too deeply"),
    "params-bad-json": (set_attr("parameters", "json", "{'n': 1"), "not valid JSON"),
    "params-wrong-type": (set_params(mu="1"), "parameters are invalid"),
    "n-as-float": (
        both(set_params(n=305.0), set_attr("/", "complete", False)),
        "n=305.0 is stored as a non-integer",
    ),
    "n_done-as-float": (set_attr("/", "n_done", 300.0), "'n_done' is 300.0"),
    "complete-as-text": (set_attr("/", "complete", "yes"), "'complete' is 'yes'"),
    "versions-list": (set_attr("parameters", "versions", "[1]"), "'versions'"),
    "rng-state-foreign": (set_attr("state", "rng_state", '{"state": 5}'), "PCG64 state"),
    "schema-array": (set_attr("/", "taichipile_schema", np.arange(3)), "not a taichipile"),
    "n_done-beyond-n": (set_attr("/", "n_done", 301), "does not fit"),
    "huge-declared-radius": (
        both(
            set_params(n=10_000_000),
            set_attr("/", "n_done", 10_000_000),
            set_attr("/", "complete", False),
            replace("particles/grains/radius", shape=(10_000_000,), dtype=float),
        ),
        "declares 80000000 bytes but the file stores 0",
    ),
    "huge-declared-contacts": (
        replace("connectivity/contacts", shape=(10**12, 2), dtype=np.int64, chunks=(1000, 2)),
        "/connectivity/contacts declares 16000000000000 bytes",
    ),
    "radius-shape": (replace("particles/grains/radius", data=np.ones(299)), "shape (299,)"),
    "position-ints": (replace("state/position", data=np.ones((300, 2), int)), "expected floats"),
    "contact-j-out-of-range": (set_values("connectivity/contacts", (0, 1), 300), "outside 0..299"),
    "floor-i-negative": (set_values("connectivity/floor_contacts", 0, -1), "outside 0..299"),
    "contact-i-not-below-j": (set_values("connectivity/contacts", (0, 0), 299), "i >= j"),
    "contacts-not-pairs": (
        replace("connectivity/contacts", data=np.zeros((5, 3), np.int64)),
        "/connectivity/contacts has shape (5, 3), expected (pairs, 2)",
    ),
    "negative-radius": (set_values("particles/grains/radius", 5, -1.0), "values <= 0"),
    "nan-position": (set_values("state/position", (3, 1), np.nan), "NaN or infinite"),
    "inf-force": (set_values("observables/contacts/force", (0, 0), np.inf), "NaN or infinite"),
    "floor-overlap-short": (
        replace("observables/floor_contacts/overlap", data=np.zeros(1)),
        "/observables/floor_contacts/overlap has shape (1,)",
    ),
    "species-out-of-range": (set_values("particles/grains/species", 7, 2), "outside 0..1"),
    "id-step-differs": (
        replace("particles/grains/id/step", data=np.arange(6)),
        "id/step differs from /particles/grains/position/step",
    ),
    "log-step-not-grains": (
        replace("observables/growth/energy/step", data=np.zeros(300, np.int64)),
        "/observables/growth/energy/step is not the grain counts 1..300",
    ),
    "schema-version-newer": (set_attr("/", "taichipile_schema_version", 3), "version 3"),
    "schema-version-text": (
        set_attr("/", "taichipile_schema_version", "2"),
        "'taichipile_schema_version' is '2'",
    ),
    "step-beyond-n": (set_values("particles/grains/position/step", 0, 301), "outside 0..300"),
    "log-short": (
        replace("observables/growth/energy/value", data=np.zeros(3)),
        "energy/value has shape",
    ),
    "missing-dataset": (lambda h5: h5.__delitem__("state/theta"), "/state/theta is missing"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_recording_refused_naming_file_and_problem(tmp_path, case):
    edit, why = HOSTILE[case]
    path = hostile(tmp_path, edit)
    with pytest.raises(RecordingError, match=re.escape(why)) as err:
        tp.load(path)
    assert str(err.value).startswith(f"{path}: ") and "\n" not in str(err.value)


# schema 1 keeps its own paths; its reader checks them as strictly
HOSTILE_SCHEMA1 = {
    "contact-j-out-of-range": (set_values("state/contacts/j", 0, 300), "outside 0..299"),
    "contact-i-not-below-j": (set_values("state/contacts/i", 0, 299), "i >= j"),
    "floor-i-negative": (set_values("state/floor/i", 0, -1), "outside 0..299"),
    "inf-floor-force": (set_values("state/floor/force", (0, 1), np.inf), "NaN or infinite"),
    "log-short": (replace("observables/growth/energy", data=np.zeros(3)), "energy has shape"),
    "negative-radius": (set_values("particles/grains/radius", 5, -1.0), "values <= 0"),
    "schema-unknown": (set_attr("/", "taichipile_schema", "taichipile-recording/9"), "not a"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE_SCHEMA1))
def test_hostile_schema1_recording_refused_naming_file_and_problem(tmp_path, case):
    edit, why = HOSTILE_SCHEMA1[case]
    path = hostile(tmp_path, edit, source=SCHEMA1)
    with pytest.raises(RecordingError, match=re.escape(why)) as err:
        tp.load(path)
    assert str(err.value).startswith(f"{path}: ") and "\n" not in str(err.value)


def test_schema1_snapshots_must_be_nan_padded(tmp_path):
    path = hostile(tmp_path, set_values("particles/grains/position/value", 0, 0.0), source=SCHEMA1)
    pile = tp.load(path)
    with pytest.raises(RecordingError, match=f"{path}: snapshot 0 is not a recorded one"):
        pile.snapshots.positions(0)
    assert len(pile.snapshots.positions(1)) == pile.snapshots.n[1]


def test_snapshot_with_a_nan_position_for_a_present_grain_is_refused(tmp_path):
    path = hostile(tmp_path, set_values("particles/grains/position/value", (2, 10, 0), np.nan))
    pile = tp.load(path)
    with pytest.raises(RecordingError, match=f"{path}: snapshot 2 is not a recorded one"):
        pile.snapshots.positions(2)


def zero_filled_snapshots(h5):
    """Snapshots that are fill values, not data: positions and ids all zero."""
    h5["particles/grains/position/value"][:] = 0.0
    h5["particles/grains/id/value"][:] = 0


def test_zero_filled_snapshots_are_refused_when_read(tmp_path):
    path = hostile(tmp_path, zero_filled_snapshots)
    pile = tp.load(path)  # the final state is sound; snapshots are read when asked for
    with pytest.raises(RecordingError, match=f"{path}: snapshot 0 is not a recorded one"):
        pile.snapshots.positions(0)


def test_valid_recording_loads_as_before():
    pile = tp.load(REFERENCE)
    assert pile.complete and pile.n == 300 and pile.contacts.i.dtype == np.int64
    for k in range(len(pile.snapshots)):
        assert len(pile.snapshots.positions(k)) == pile.snapshots.n[k]


def test_programs_refuse_hostile_recordings_in_one_line(tmp_path):
    resumable = hostile(tmp_path, HOSTILE["n-as-float"][0], "n305.h5")
    r = subprocess.run(
        [*GROW, "--quiet", "--no-render", "--out", str(resumable), "--resume"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    one_line_exit_2(r, str(resumable), "n=305.0")
    negative = hostile(tmp_path, HOSTILE["negative-radius"][0], "negative.h5")
    r = subprocess.run(
        [*RENDER, str(negative), "--scene", "pile", "--out", str(tmp_path / "x.png")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    one_line_exit_2(r, str(negative), "values <= 0")
    assert not (tmp_path / "x.png").exists()


# --------------------------------------------------------------------------- aggregation
def reference_campaign(root: Path) -> tuple[Path, str]:
    """A one-pile campaign whose pile is the committed reference (same parameters)."""
    idx = Index.open(root, Campaign.from_cli(["mu=1", "n=300"], seeds=1))
    idx.save()
    ((name, task),) = idx.tasks.items()
    assert task.task.params == tp.load(REFERENCE).params
    (root / "piles").mkdir()
    return root / task.recording, name


@pytest.mark.parametrize(
    "edit, why",
    [
        (set_values("particles/grains/radius", slice(None), -0.5), "values <= 0"),
        (zero_filled_snapshots, "not a recorded one"),
    ],
    ids=["negative-radii", "zero-filled-snapshots"],
)
def test_aggregation_reports_and_skips_a_hostile_pile(tmp_path, edit, why):
    recording, name = reference_campaign(tmp_path / "c")
    hostile(recording.parent, edit, recording.name)
    rep = ens.aggregate(tmp_path / "c")
    assert rep.added == [] and why in rep.skipped[name] and recording.name in rep.skipped[name]
    assert ens.Summary(rep.summary).points == []  # nothing averaged in
    shutil.copyfile(REFERENCE, recording)  # the real pile is added next time
    rep = ens.aggregate(tmp_path / "c")
    assert rep.added == [name] and not rep.skipped


def test_malformed_summary_is_one_error_naming_it_and_is_not_replaced(tmp_path):
    recording, name = reference_campaign(tmp_path / "c")
    shutil.copyfile(REFERENCE, recording)
    summary = ens.aggregate(tmp_path / "c").summary
    with h5py.File(summary, "r+") as h5:  # ours (schema, measures), its point damaged
        point = next(iter(h5["points"]))
        h5[f"points/{point}"].attrs["keys"] = "{not json"
    before = summary.read_bytes()
    with pytest.raises(ens.SummaryError, match=f"{summary}: malformed summary.*--rebuild"):
        ens.aggregate(tmp_path / "c")
    with pytest.raises(ens.SummaryError, match=f"{summary}: malformed summary"):
        ens.Summary(summary)
    assert summary.read_bytes() == before
    r = subprocess.run(
        [*ENSEMBLE, "aggregate", str(tmp_path / "c"), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    one_line_exit_2(r, str(summary), "malformed summary")
    assert ens.aggregate(tmp_path / "c", rebuild=True).added == [name]
    summary.write_text("not HDF5")
    with pytest.raises(ens.SummaryError, match=f"{summary}: malformed summary"):
        ens.Summary(summary)
