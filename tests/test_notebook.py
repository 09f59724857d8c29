"""Notebooks in a real, fresh Jupyter kernel: the quick-start shows its plots inline
(its first plot is ``pile.plot``, before pyplot was ever imported), runs from outside the
checkout, and ``tp.grow`` prints none of Taichi's start-up lines."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "docs" / "notebooks" / "quickstart.ipynb"


def _execute(nb, cwd: Path, timeout: int = 300):
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nbclient.NotebookClient(
        nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(cwd)}}
    ).execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    outputs = [list(c.get("outputs", [])) for c in code]
    errors = [o for out in outputs for o in out if o.get("output_type") == "error"]
    assert not errors, errors
    return code, outputs


def _images(outputs) -> int:
    return sum("image/png" in o.get("data", {}) for o in outputs)


def test_quickstart_shows_pile_plot_first_in_a_fresh_kernel_outside_the_checkout(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    code, outputs = _execute(nb, tmp_path)  # no recordings/ folder anywhere above it
    # the pile's one-line repr / HTML table, then pile.plot with no pyplot imported before
    shown = outputs[0][-1]["data"]
    assert "text/html" in shown and "Pile(n=300" in shown["text/plain"]
    assert code[1].source.startswith("pile.plot(")
    assert not any("matplotlib" in c.source for c in code[:2])
    assert _images(outputs[1]) == 1  # once: not twice when pyplot's formatter comes later
    assert _images(outputs[2]) == 1  # a pyplot histogram still shows after it
    assert "angle of repose" in outputs[3][0]["text"]


def test_grow_in_a_notebook_is_quiet_and_plot_shows_after_pyplot_import(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        # pyplot imported first registers no figure display either (until it draws)
        nbformat.v4.new_code_cell("import matplotlib.pyplot as plt\nimport taichipile as tp"),
        nbformat.v4.new_code_cell("pile = tp.grow(n=8, seed=0)"),
        nbformat.v4.new_code_cell("pile.contacts"),
        nbformat.v4.new_code_cell("pile.plot('pile')"),
        nbformat.v4.new_code_cell("plt.plot([0, 1], [0, 1]);"),
    ]
    _, outputs = _execute(nb, tmp_path, timeout=600)
    streams = "".join(o.get("text", "") for o in outputs[1] if o["output_type"] == "stream")
    assert streams == ""  # no "[Taichi] Starting ...", "Graphical python shell", warnings
    text = outputs[2][0]["data"]["text/plain"]
    assert text.startswith("Contacts(") and len(text) < 100, text
    assert _images(outputs[3]) == 1
    assert _images(outputs[4]) == 1  # pyplot's own figure, drawn afterwards, shows once
