"""apps/theory.py and the figures (taichipile.theory.plots, report)."""

import subprocess
import sys
from pathlib import Path

import pytest
from app_loader import load_app

ROOT = Path(__file__).resolve().parents[1]
APP = ROOT / "apps" / "theory.py"


def _app():
    return load_app("theory")


def test_import_starts_neither_taichi_nor_matplotlib():
    code = (
        "import sys; import taichipile.theory as th; th.solve_from_surface(0.3, th.TanhPsi(0.3));"
        "print('taichi' in sys.modules, 'matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "False"]


@pytest.mark.parametrize(
    "args, word",
    [
        (["--phi", "0.9"], "phi"),
        (["--phi", "0"], "phi"),
        (["--beta", "-3"], "beta"),
        (["--beta", "0"], "beta"),
        (["--N", "0.5"], "N"),
        (["--phi", "abc"], "phi"),
        (["--bogus"], "unrecognized"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(args, word, capsys):
    with pytest.raises(SystemExit) as exc:
        rc = _app().main(args)
        raise SystemExit(rc)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and word in err


def test_key_numbers_and_plots(tmp_path, capsys):
    mod = _app()
    assert mod.main(["--phi", "0.36", "--beta", "3", "--N", "1000"]) == 0
    out = capsys.readouterr().out
    for text in ("s_zz: 0.7937755", "alpha_sing", "phi_c exact", "Y2 > 1 on", "critical phi"):
        assert text in out
    from taichipile.theory.plots import theory_figures

    paths = theory_figures(tmp_path, phi_values=(0.2, 0.36), N=1000)
    names = {p.name for p in paths}
    assert names == {
        f"{n}.png" for n in ("numsol", "stab", "szzxxfig", "half", "dip", "fit", "psifit2")
    }
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
