"""The explorer in a real browser: headless Chromium (Debian's /usr/bin/chromium, driven
by Playwright from pip, no browser download) on pages served on 127.0.0.1 by the command
itself. Recordings: the page loads, the slider scrubs the snapshots, a click on a grain
shows its forces; live growth: pause holds the count, step adds exactly one grain, the
growth finishes into its recording; watch: a replaced recording is followed, a bad one
is named on the page and in the terminal. Each test takes its mode's screenshot; with
TAICHIPILE_SCREENSHOTS=1 they replace the README's (docs/images/explore_*.png).

Bokeh renders into shadow DOM; Playwright's CSS and text locators pierce it. Every wait
is bounded and polls for its condition (the machine may be loaded).
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
if not CHROMIUM.exists():
    pytest.skip(
        f"{CHROMIUM} is absent (apt-get install chromium): no browser tests",
        allow_module_level=True,
    )
pytest.importorskip("bokeh")
sync_api = pytest.importorskip("playwright.sync_api")

import taichipile as tp  # noqa: E402
from taichipile.explore import data  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "recordings" / "reference_n300_mu1.h5"
IMAGES = ROOT / "docs" / "images"
START_TIMEOUT = 90.0  # seconds for a server to answer (imports, Taichi on a loaded machine)
WAIT_MS = 30_000  # for a page to show a state
VIEWPORT = {"width": 1280, "height": 900}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ExplorerProcess:
    """``python -m taichipile.explore ARGS --port P`` with its output in files."""

    def __init__(self, tmp_path: Path, *args: str):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}/"
        self.stdout = tmp_path / f"explore_{self.port}.out"
        self.stderr = tmp_path / f"explore_{self.port}.err"
        with open(self.stdout, "w") as out, open(self.stderr, "w") as err:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "taichipile.explore", *args, "--port", str(self.port)],
                cwd=ROOT,
                stdout=out,
                stderr=err,
            )
        self._wait_until_serving()

    def _wait_until_serving(self) -> None:
        end = time.monotonic() + START_TIMEOUT
        while time.monotonic() < end:
            if self.proc.poll() is not None:
                raise AssertionError(f"the explorer exited: {self.stderr.read_text()}")
            try:
                with urllib.request.urlopen(self.url, timeout=5) as r:
                    if r.status == 200:
                        return
            except OSError:
                time.sleep(0.2)
        raise AssertionError(f"no answer on {self.url} within {START_TIMEOUT} s")

    def stop(self) -> int:
        """SIGTERM (the server stops its growth after a checkpoint), then wait."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        return self.proc.returncode


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture()
def page(browser):
    pg = browser.new_page(viewport=VIEWPORT)
    pg.set_default_timeout(WAIT_MS)
    yield pg
    pg.close()


@pytest.fixture()
def serve(tmp_path):
    started = []

    def start(*args: str) -> ExplorerProcess:
        started.append(ExplorerProcess(tmp_path, *args))
        return started[-1]

    yield start
    for p in started:
        p.stop()


def text_of(page, pattern: str) -> str:
    """The text of the first element matching the regular expression (waits for it)."""
    loc = page.get_by_text(re.compile(pattern)).first
    loc.wait_for()
    return loc.inner_text()


def wait_text(page, pattern: str, timeout_ms: int = WAIT_MS) -> str:
    page.get_by_text(re.compile(pattern)).first.wait_for(timeout=timeout_ms)
    return text_of(page, pattern)


def screen_point(page, x: float, y: float) -> tuple[float, float]:
    """Page pixel of data point (x, y) in the first pile figure, from Bokeh's own scales."""
    return tuple(
        page.evaluate(
            """([x, y]) => {
              const figures = [];
              const walk = (v) => {
                if (v.frame && v.renderer_views) figures.push(v);
                for (const c of (v.child_views ?? [])) walk(c);
              };
              for (const v of Object.values(Bokeh.index)) walk(v);
              const f = figures[0];
              const box = f.el.getBoundingClientRect();
              return [box.left + f.frame.x_scale.compute(x), box.top + f.frame.y_scale.compute(y)];
            }""",
            [x, y],
        )
    )


def screenshot(page, name: str, tmp_path: Path) -> None:
    """The mode's picture: into docs/images where TAICHIPILE_SCREENSHOTS=1 (to refresh the
    README's), else into the test's temporary folder, so that a test run changes no file."""
    page.wait_for_timeout(300)  # for the canvas to paint what the text already shows
    folder = IMAGES if os.environ.get("TAICHIPILE_SCREENSHOTS") == "1" else tmp_path
    path = folder / f"explore_{name}.png"
    page.screenshot(path=str(path))
    assert 10_000 < path.stat().st_size < 250_000


def test_recordings_page_scrubs_and_shows_a_clicked_grains_forces(serve, page, tmp_path):
    pile = tp.load(REFERENCE)
    server = serve(str(REFERENCE))
    page.goto(server.url)
    wait_text(page, r"snapshot 6 of 6: 300 grains")
    handle = page.locator(".noUi-handle").first
    handle.focus()
    handle.press("ArrowLeft")
    wait_text(page, r"snapshot 5 of 6: 250 grains")
    handle.press("End")
    handle.press("Home")
    wait_text(page, r"snapshot 1 of 6: 50 grains")
    page.get_by_role("button", name=re.compile("play")).click()  # plays to the end
    wait_text(page, r"snapshot 6 of 6: 300 grains")
    page.get_by_text("force chains", exact=True).click()
    wait_text(page, r"spanning f\* = ")
    grain = int(np.argmin(np.hypot(pile.x[:, 0] - 4.0, pile.x[:, 1] - 10.0)))  # inside
    page.mouse.click(*screen_point(page, *pile.x[grain]))
    text = wait_text(page, rf"grain {grain} \(radius")
    gf = data.grain_forces(pile, grain)
    assert f"{len(gf.contacts['partner'])} contacts" in text
    assert f"|F|/(m_i g) = {gf.residual:.2e}" in text
    first_partner = str(int(gf.contacts["partner"][0]))
    page.locator(".slick-cell").filter(has_text=re.compile(rf"^{first_partner}$")).first.wait_for()
    screenshot(page, "recordings", tmp_path)


def test_live_growth_pause_holds_and_step_adds_one_grain(serve, page, tmp_path):
    out = tmp_path / "live.h5"
    n = 40
    args = ("--grow", "--n", str(n), "--mu", "0.1", "--delay", "0.15", "--out", str(out))
    server = serve(*args)
    page.goto(server.url)
    wait_text(page, r"grains done: [1-9]\d* of 40; running", timeout_ms=60_000)
    page.get_by_role("button", name=re.compile("pause")).click()
    held = int(re.search(r"done: (\d+)", wait_text(page, r"of 40; paused")).group(1))
    wait_text(page, rf"the pile where the growth is held \({held} grains\)")
    time.sleep(1.5)  # the growth is held: the count must not move
    assert re.search(rf"done: {held} of 40; paused", text_of(page, r"grains done"))
    page.get_by_role("button", name="step one grain").click()
    wait_text(page, rf"grains done: {held + 1} of 40; paused")
    wait_text(page, rf"the pile where the growth is held \({held + 1} grains\)")
    time.sleep(1.0)
    assert re.search(rf"done: {held + 1} of 40; paused", text_of(page, r"grains done"))
    page.get_by_role("button", name=re.compile("resume")).click()
    wait_text(page, r"grains done: 40 of 40; finished", timeout_ms=60_000)
    screenshot(page, "live", tmp_path)
    assert server.stop() == 0
    pile = tp.load(out)
    assert pile.complete and pile.n == n


def test_watch_follows_a_replaced_recording_and_names_a_bad_one(serve, page, tmp_path):
    reference = tp.load(REFERENCE)
    watched = tmp_path / "watched.h5"
    first = tp.Pile.from_arrays(reference.x[:150], reference.radius[:150], params=reference.params)
    first.save(watched)
    server = serve("--watch", str(watched))
    page.goto(server.url)
    wait_text(page, r"following .*150 of 300 grains")
    tmp = tmp_path / ".watched.h5.tmp"
    reference.save(tmp)
    os.replace(tmp, watched)  # as grow's checkpoints do
    wait_text(page, r"following .*300 of 300 grains")
    page.get_by_text("\u03a8 directions", exact=True).click()
    wait_text(page, r"major principal axis in each plaquette")
    screenshot(page, "watch", tmp_path)
    tmp.write_bytes(b"this is not a recording")
    os.replace(tmp, watched)
    wait_text(page, r"cannot read the recording: .*not a readable HDF5 file")
    end = time.monotonic() + 30
    while "cannot read the recording" not in server.stderr.read_text():
        assert time.monotonic() < end, "no message in the terminal"
        time.sleep(0.2)
    assert "Traceback" not in server.stderr.read_text()
