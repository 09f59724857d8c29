"""Bad files are refused with one error naming the file and the problem, never
half-read: hostile recordings (edited from a real one with h5py), campaign indexes and
summaries; an aggregation reports and skips a bad pile instead of averaging it in."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from taichipile.ensemble.campaign import Campaign
from taichipile.ensemble.index import CampaignDirError, Index

ROOT = Path(__file__).resolve().parents[1]
ENSEMBLE = [sys.executable, str(ROOT / "apps/ensemble.py")]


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
