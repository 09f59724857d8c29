"""The quick-start notebook runs in a real Jupyter kernel and shows its plots inline
(importing taichipile.render must not switch the kernel's inline backend)."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "docs" / "notebooks" / "quickstart.ipynb"


def test_quickstart_notebook_shows_inline_images():
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}
    ).execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    outputs = [[o for o in c.get("outputs", [])] for c in code]
    assert not any(o.get("output_type") == "error" for out in outputs for o in out)
    # the pile's one-line repr / HTML table, a pyplot histogram and the pile's own scene
    shown = outputs[0][-1]["data"]
    assert "text/html" in shown and "Pile(n=300" in shown["text/plain"]
    assert any("image/png" in o.get("data", {}) for o in outputs[1])
    assert any("image/png" in o.get("data", {}) for o in outputs[2])
    assert "angle of repose" in outputs[3][0]["text"]
