"""What a user of a plain (non-editable) ``pip install`` meets: a closed pipe, piped
stderr, the command-line options, import cost, install hints, defaults outside a
checkout, the package's metadata and data, and the quick-start from an installed wheel."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import h5py
import pytest

import taichipile as tp
from taichipile.cli.main import SUBCOMMANDS

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "ENABLE_TAICHI_HEADER_PRINT": "0"}
CLI = [sys.executable, "-m", "taichipile.cli.main"]


def _into_a_closed_pipe(args: list[str]) -> subprocess.CompletedProcess:
    """Run the CLI with its stdout a pipe whose reader has already gone."""
    read, write = os.pipe()
    os.close(read)
    try:
        return subprocess.run(
            [*CLI, *args], stdout=write, stderr=subprocess.PIPE, text=True, timeout=300, env=ENV
        )
    finally:
        os.close(write)


@pytest.mark.parametrize(
    "args",
    [["--help"], ["--version"], ["theory"], ["theory", "--N", "100"]]
    + [[name, "--help"] for name in SUBCOMMANDS],
    ids=lambda a: " ".join(a),
)
def test_a_closed_pipe_ends_every_command_quietly(args):
    p = _into_a_closed_pipe(args)
    assert p.stderr == ""  # no traceback, no "Exception ignored ... BrokenPipeError"
    # 128 + SIGPIPE, as a Unix tool; argparse's help swallows the error itself (exit 0)
    assert p.returncode == (0 if args[-1] == "--help" and len(args) == 2 else 141)


def test_every_subcommand_goes_through_the_one_pipe_guard(monkeypatch, capsys):
    """A subcommand that meets a closed pipe anywhere ends with 141, not a traceback."""
    import types

    from taichipile.cli import main as cli_main

    def closed(argv, prog):
        print("some output")
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setitem(sys.modules, "fake_subcommand", types.SimpleNamespace(main=closed))
    monkeypatch.setitem(cli_main.SUBCOMMANDS, "fake", ("fake_subcommand", "a test"))
    assert cli_main.main(["fake"]) == 141


def test_grow_names_its_author_and_ends_its_piped_view_with_a_newline(tmp_path):
    out = tmp_path / "a.h5"
    p = subprocess.run(
        [*CLI, "grow", "--n", "6", "--no-render", "--author", "Ada Lovelace", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        env=ENV,
    )
    assert p.returncode == 0, p.stderr
    assert "relaxations not converged so far" in p.stderr  # the live view was drawn
    assert p.stderr.endswith("\n"), repr(p.stderr[-80:])  # 2>&1 puts stdout on a line of its own
    with h5py.File(out) as h5:
        assert h5["h5md/author"].attrs["name"].decode() == "Ada Lovelace"


def test_grow_documents_arch_and_author():
    from taichipile.cli.grow import build_parser

    actions = {a.dest: a for a in build_parser()._actions}
    assert "GPU" in actions["arch"].help and "TAICHIPILE_AUTHOR" in actions["author"].help


def test_importing_render_leaves_scipy_stats_out():
    code = "import sys, taichipile.render; print('scipy.stats' in sys.modules)"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert p.stdout.strip() == "False"


def test_install_hints_give_the_wheel_form():
    from taichipile.explore import MISSING_BOKEH
    from taichipile.extras import MissingExtra, require

    assert 'pip install "taichipile[explore]"' in MISSING_BOKEH
    with pytest.raises(MissingExtra, match=r'pip install "taichipile\[export\]"'):
        require("no_such_module_here", "export")


def test_result_folders_default_to_the_run_outside_a_checkout(tmp_path, monkeypatch):
    from taichipile.cli import bench, figures, in_checkout

    assert in_checkout(ROOT) and not in_checkout(tmp_path)
    monkeypatch.chdir(ROOT)
    assert figures.default_figures_dir("quick") == Path("docs/figures/quick")
    assert bench.default_results("memory") == Path("benchmarks/results")
    monkeypatch.chdir(tmp_path)
    assert figures.default_figures_dir("quick") == Path("figures_quick")
    assert bench.default_results("memory") == Path("bench_memory")
    helps = [a.help for a in figures.build_parser()._actions if a.dest == "out"]
    assert "figures_<scale>" in helps[0]


def test_package_metadata_and_data():
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["authors"] and "Typing :: Typed" in project["classifiers"]
    assert {"ovito>=3.10", "MDAnalysis>=2.7"} <= set(project["optional-dependencies"]["interop"])
    package = Path(tp.__file__).parent
    assert (package / "py.typed").is_file()
    shipped = tp.examples.reference()
    assert shipped.is_relative_to(package)
    # the same bytes as the checkout's reference (which tests/test_reproducible.py regrows)
    assert shipped.read_bytes() == (ROOT / "recordings" / "reference_n300_mu1.h5").read_bytes()


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    p = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    if p.returncode != 0 and "No module named pip" in p.stderr:
        pytest.skip("pip is not in this environment")
    assert p.returncode == 0, p.stderr
    (built,) = out.glob("taichipile-*.whl")
    return built


@pytest.mark.slow
def test_the_wheel_ships_its_data_and_the_quickstart_runs_from_it(wheel, tmp_path):
    names = zipfile.ZipFile(wheel).namelist()
    assert "taichipile/py.typed" in names and "taichipile/examples/reference_n300_mu1.h5" in names
    pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site),
         str(wheel)],
        check=True, capture_output=True, timeout=600,
    )  # fmt: skip
    work = tmp_path / "elsewhere"
    work.mkdir()
    run = (
        "import nbclient, nbformat, sys\n"
        f"nb = nbformat.read({str(ROOT / 'docs/notebooks/quickstart.ipynb')!r}, as_version=4)\n"
        "nbclient.NotebookClient(nb, timeout=300, kernel_name='python3').execute()\n"
        "import taichipile\n"
        "print(taichipile.__file__)\n"
        "print(sum('image/png' in o.get('data', {}) for c in nb.cells"
        " for o in c.get('outputs', [])))\n"
    )
    env = {**ENV, "PYTHONPATH": str(site)}  # the wheel's taichipile, not the checkout's
    p = subprocess.run(
        [sys.executable, "-c", run], cwd=work, env=env, capture_output=True, text=True, timeout=600
    )
    assert p.returncode == 0, p.stderr[-3000:]
    where, images = p.stdout.split()
    assert Path(where).is_relative_to(site) and int(images) == 2
