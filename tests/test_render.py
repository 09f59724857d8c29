"""Every scene renders a non-blank image of the requested size; the render app refuses
bad recordings with one line and exit 2, overwriting nothing."""

import struct
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

import taichipile as tp
from taichipile.render import SCENES, render_scene

ROOT = Path(__file__).resolve().parents[1]


def png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def not_blank(path: Path) -> bool:
    from matplotlib.image import imread

    img = imread(path)[..., :3].reshape(-1, 3)
    colours = np.unique(np.round(img * 255).astype(np.uint8), axis=0)
    return len(colours) > 20 and float(img.std()) > 0.02


@pytest.mark.parametrize("name", list(SCENES))
def test_every_scene_renders_a_non_blank_png_of_the_requested_size(name, ensemble, tmp_path):
    piles = ensemble[:1] if name in ("pile", "chains") else ensemble
    out = render_scene(name, piles, tmp_path / f"{name}.png", size=(4.0, 3.0), dpi=60)
    assert png_size(out) == (240, 180)
    assert not_blank(out)


def test_scene_options_and_single_pile_titles(ensemble, tmp_path):
    out = render_scene("pile", ensemble, tmp_path / "p.png", size=(3, 2), dpi=50, color="pressure")
    assert png_size(out) == (150, 100) and not_blank(out)
    out = render_scene("psi", ensemble[0], tmp_path / "psi.svg", size=(3, 2), color="P")
    text = out.read_text()
    assert text.lstrip().startswith("<?xml") and "noisy" in text
    pdf = render_scene("chains", ensemble[0], tmp_path / "c.pdf", size=(3, 2), threshold=1.0)
    assert pdf.read_bytes()[:4] == b"%PDF"


def test_bad_requests_raise_and_leave_files_alone(stack, ensemble, tmp_path):
    keep = tmp_path / "keep.png"
    keep.write_bytes(b"old")
    with pytest.raises(ValueError, match="unknown scene"):
        render_scene("nope", ensemble, keep)
    with pytest.raises(ValueError, match="image format"):
        render_scene("pile", ensemble, tmp_path / "x.jpg")
    with pytest.raises(ValueError, match="no option"):
        render_scene("pile", ensemble, keep, threshold=1)
    with pytest.raises(ValueError, match="too small"):
        render_scene("psi", stack, keep)  # three grains: no triangle fit
    assert keep.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == [
        "keep.png"
    ]


def test_layers_import_nothing_they_must_not():
    code = (
        "import sys, taichipile, taichipile.analysis;"
        "assert 'matplotlib' not in sys.modules and 'taichi' not in sys.modules;"
        "import taichipile.render; assert 'taichi' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_no_module_switches_the_backend(tmp_path):
    """A notebook's backend survives importing and using render, figures and the theory
    plots (they draw on Figure objects; an Agg switch would kill inline plots)."""
    code = (
        "import matplotlib; matplotlib.use('svg');"
        "import taichipile.render, taichipile.figures, taichipile.theory.plots as tpl;"
        "from taichipile.analysis import synthetic as syn;"
        f"taichipile.render.render_scene('pile', [syn.stack3()], r'{tmp_path}/p.png');"
        f"tpl.theory_figures(r'{tmp_path}', phi_values=(0.36,));"
        "assert matplotlib.get_backend() == 'svg', matplotlib.get_backend()"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
    assert (tmp_path / "p.png").stat().st_size > 1000 and len(list(tmp_path.glob("*.png"))) > 3


# --------------------------------------------------------------------------- the app


@pytest.fixture(scope="module")
def app():
    from taichipile.cli import render

    return render


@pytest.fixture(scope="module")
def recording(ensemble, tmp_path_factory):
    return ensemble[0].save(tmp_path_factory.mktemp("rec") / "pile.h5")


def run_app(app, argv, capsys):
    with pytest.raises(SystemExit) as e:
        app.main([str(a) for a in argv])
    err = capsys.readouterr().err
    return e.value.code, err


def test_app_writes_the_scene(app, recording, tmp_path, capsys):
    out = tmp_path / "chains.png"
    rc = app.main(
        [str(recording), "--scene", "chains", "--out", str(out), "--size", "3", "2", "--dpi", "40"]
    )
    assert rc == 0 and png_size(out) == (120, 80)
    assert f"wrote {out}" in capsys.readouterr().out
    rc = app.main([str(recording), str(recording), "--scene", "basepressure"])
    assert rc == 0 and (recording.parent / "pile_basepressure.png").is_file()


def test_app_refuses_to_overwrite_an_image_unless_force(app, recording, tmp_path, capsys):
    out = tmp_path / "old.png"
    out.write_bytes(b"old")
    argv = [recording, "--scene", "pile", "--out", out, "--size", "2", "2", "--dpi", "20"]
    code, err = run_app(app, argv, capsys)
    assert code == 2 and err.count("\n") == 1 and "exists" in err and "--force" in err
    assert out.read_bytes() == b"old"
    assert app.main([str(a) for a in argv] + ["--force"]) == 0 and png_size(out) == (40, 40)


def test_app_refuses_bad_recordings(app, recording, tmp_path, capsys):
    out = tmp_path / "out.png"
    out.write_bytes(b"old")
    truncated = tmp_path / "truncated.h5"
    truncated.write_bytes(recording.read_bytes()[:2000])
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as h5:
        h5["data"] = np.arange(3)
    text = tmp_path / "notes.h5"
    text.write_text("not hdf5")
    for bad in (tmp_path / "missing.h5", truncated, foreign, text):
        argv = [recording, bad, "--scene", "pile", "--out", out, "--force"]
        code, err = run_app(app, argv, capsys)
        assert code == 2
        assert (
            err.count("\n") == 1 and str(bad) in err and err.startswith("taichipile render: error:")
        )
    assert out.read_bytes() == b"old"


def test_app_refuses_a_pile_too_small_for_the_scene(app, stack, tmp_path, capsys):
    rec = stack.save(tmp_path / "stack.h5")
    out = tmp_path / "psi.png"
    code, err = run_app(app, [rec, "--scene", "psi", "--out", out], capsys)
    assert code == 2 and str(rec) in err and "too small" in err and not out.exists()
    code, err = run_app(app, [rec, "--scene", "roughness", "--color", "Y"], capsys)
    assert code == 2 and "--color" in err
    code, err = run_app(app, [rec, "--scene", "pile", "--option", "grains=small"], capsys)
    assert code == 2 and "'grains'" in err and "'pile' takes color" in err
    code, err = run_app(app, [rec, "--scene", "basepressure", "--option", "grains"], capsys)
    assert code == 2 and "NAME=VALUE" in err
    code, err = run_app(app, [rec, "--scene", "basepressure", "--option", "method=voronoi"], capsys)
    assert code == 2 and "method='voronoi'" in err and "footprint" in err


def test_app_passes_scene_options(app, recording, tmp_path, capsys):
    outs = {}
    for opt in ("method=footprint", "method=cell_sum"):
        outs[opt] = tmp_path / f"{opt.split('=')[1]}.svg"
        argv = [recording, "--scene", "basepressure", "--option", opt, "--out", outs[opt]]
        assert app.main([str(a) for a in argv]) == 0
    # the two pressures are different curves, and the title says which
    a, b = (outs[k].read_text() for k in ("method=footprint", "method=cell_sum"))
    assert "footprint" in a and "summed per cell" in b


def test_pile_scenes_fit_the_pile_and_y_is_centred_at_one(tmp_path):
    """A wide pile's image is not mostly blank; Y = 1 (the stability limit) is the
    diverging map's centre, so 1 < Y reads as unstable."""
    from matplotlib.image import imread

    from taichipile.render import style
    from taichipile.render.scenes import fitted_size

    pile = tp.load(ROOT / "recordings" / "reference_n300_mu1.h5")
    w, h = fitted_size("chains", [pile])
    assert w == 8.0 and h < 0.5 * w  # the reference pile is about three times as wide
    assert fitted_size("roughness", [pile]) == (6.4, 4.8)
    path = render_scene("chains", [pile], tmp_path / "c.png", dpi=60)
    img = imread(path)[..., :3]
    blank_rows = np.mean(np.all(img > 0.98, axis=(1, 2)))
    assert blank_rows < 0.25, blank_rows
    norm = style.y_norm(2.2)
    assert norm(1.0) == 0.5 and norm(0.0) == 0.0 and norm(2.2) == 1.0
    assert style.y_norm(0.6).vmax > 1.0  # a stable field still has Y = 1 at the centre
