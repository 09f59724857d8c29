"""The thermo-style growth log agrees with the per-grain log of the recording."""

import numpy as np
import pytest

import taichipile as tp
from taichipile.thermo import COLUMNS, ThermoLog


def test_thermo_lines_summarise_the_per_grain_log(ti_backend, tmp_path):
    path = tmp_path / "pile.log"
    pile = tp.grow(n=45, seed=3, callback=ThermoLog(path, every=20))
    lines = path.read_text().splitlines()
    assert lines[0].startswith("#") and lines[0].split()[1:] == [c for c, _ in COLUMNS]
    rows = [ln.split() for ln in lines[1:]]
    assert [int(r[0]) for r in rows] == [20, 40, 45]  # every 20 grains and the last
    its, slips = pile.log["iterations"], pile.log["slips"]
    for r, (a, b) in zip(rows, [(0, 20), (20, 40), (40, 45)]):
        assert float(r[1]) == pytest.approx(np.median(its[a:b]), abs=0.5)
        assert int(r[2]) == its[a:b].max()
        assert int(r[4]) == slips[a:b].sum()
        assert int(r[5]) == int((~pile.log["converged"][a:b]).sum())
    assert float(rows[-1][3]) == pytest.approx(pile.log["max_force"][-1], rel=1e-2)
    assert int(rows[-1][6]) == len(pile.contacts)


def test_bad_interval_is_refused(tmp_path):
    with pytest.raises(ValueError, match="every=0 is invalid: expected an integer >= 1"):
        ThermoLog(tmp_path / "x.log", every=0)
