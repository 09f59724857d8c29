"""On grown piles (any recordings/reference_*.h5 in the repository; skipped when there
are none): the stress carried across horizontal lines equals the weight above within 1%,
and the analyses run."""

from pathlib import Path

import numpy as np
import pytest

import taichipile as tp
from taichipile import analysis as an

REFERENCES = sorted((Path(__file__).resolve().parents[1] / "recordings").glob("reference_*.h5"))


@pytest.mark.skipif(not REFERENCES, reason="no recordings/reference_*.h5")
@pytest.mark.parametrize("path", REFERENCES, ids=[p.name for p in REFERENCES])
def test_grown_pile_carries_its_weight(path):
    pile = tp.load(path)
    top = float(pile.x[:, 1].max())
    for y in np.linspace(0.2, top - 1.0, 25):
        w = an.weight_above(pile, y)
        assert an.load_across(pile, y)[1] == pytest.approx(w, rel=0.01)
    carried, weight = an.row_balance(pile)
    np.testing.assert_allclose(carried, weight, rtol=0.01, atol=0.01 * weight.max())
    bp = an.base_pressure(pile, component="normal")
    assert bp.total[0] == pytest.approx(1.0, rel=0.01)
    assert an.chain_threshold(pile).value > 0
    assert 0 < an.angle_of_repose(pile).value < np.pi / 4
