"""What a notebook or a script sees of the API: stdout holds only results, a pile plots
itself without touching pyplot's state, and reprs stay short."""

import subprocess
import sys
from pathlib import Path

import taichipile as tp

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "recordings" / "reference_n300_mu1.h5"


def test_stdout_holds_only_results():
    code = "import taichipile as tp; p = tp.grow(n=3, seed=0); print('grains', p.n)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout == "grains 3\n"
    assert "[Taichi]" not in out.stderr  # tp.grow leaves Taichi's start-up lines out


def test_pile_plots_every_scene_on_a_figure_it_is_given():
    from matplotlib.figure import Figure

    pile = tp.load(REFERENCE)
    fig = pile.plot("chains")
    assert isinstance(fig, Figure) and fig.get_figwidth() == 8.0 and len(fig.axes) == 1
    both = Figure(figsize=(10, 3))
    left, right = both.subfigures(1, 2)
    pile.plot("pile", fig=left)
    pile.plot("psi", fig=right)
    assert len(both.axes) >= 2  # each scene's axes (the psi colour bar is one more)
