"""How fast the explorer's recordings page answers, in headless Chromium (Playwright).

    python tools/explore_timings.py RECORDING [--repeat 5] [--port 5123]

Starts ``taichipile explore RECORDING``, then times, ``--repeat`` times each (median and
range in seconds): the first usable page (navigation to the slider's text and the
grains drawn), a slider step (a key on the handle to the new snapshot's text) and a
click on a grain (to its forces' text). Also the JavaScript the page fetched. Wall
clock: compare runs of one machine, in one session.
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np

CHROMIUM = "/usr/bin/chromium"


def _serve(recording: Path, port: int) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-m", "taichipile.explore", str(recording), "--port", str(port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    end = time.monotonic() + 120
    while time.monotonic() < end:
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5)
            return proc
        except OSError:
            time.sleep(0.3)
    proc.kill()
    raise SystemExit("the explorer did not answer within 120 s")


def _grain_point(page, x: float, y: float) -> tuple[float, float]:
    return tuple(
        page.evaluate(
            """([x, y]) => {
              const figures = [];
              const walk = (v) => {
                if (v.frame && v.renderer_views) figures.push(v);
                for (const c of (v.child_views ?? [])) walk(c);
              };
              for (const v of Object.values(Bokeh.index)) walk(v);
              const f = figures[0], box = f.el.getBoundingClientRect();
              return [box.left + f.frame.x_scale.compute(x), box.top + f.frame.y_scale.compute(y)];
            }""",
            [x, y],
        )
    )


def measure(recording: Path, repeat: int, port: int) -> dict[str, list[float]]:
    from playwright.sync_api import sync_playwright

    import taichipile as tp

    pile = tp.load(recording)
    grains = np.argsort(np.hypot(pile.x[:, 0], pile.x[:, 1] - 0.3 * pile.x[:, 1].max()))
    proc = _serve(recording, port)
    times: dict[str, list[float]] = {"first usable page": [], "slider step": [], "click": []}
    scripts: dict[str, int] = {}
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
            for r in range(repeat):
                page = browser.new_page(viewport={"width": 1400, "height": 1000})
                page.set_default_timeout(120_000)
                page.on(
                    "response",
                    lambda resp: scripts.__setitem__(
                        resp.url.split("?")[0], len(resp.body()) if ".js" in resp.url else 0
                    ),
                )
                t = time.perf_counter()
                page.goto(f"http://127.0.0.1:{port}/")
                page.get_by_text(re.compile(r"snapshot \d+ of \d+")).first.wait_for()
                page.wait_for_function("() => Object.keys(Bokeh.index).length > 0")
                times["first usable page"].append(time.perf_counter() - t)
                handle = page.locator(".noUi-handle").first
                handle.focus()
                for key, k in (("Home", 1), ("ArrowRight", 2)):
                    t = time.perf_counter()
                    handle.press(key)
                    page.get_by_text(re.compile(rf"snapshot {k} of")).first.wait_for()
                    if key == "ArrowRight":
                        times["slider step"].append(time.perf_counter() - t)
                handle.press("End")
                page.get_by_text(re.compile(r"snapshot (\d+) of \1")).first.wait_for()
                g = int(grains[r])
                t = time.perf_counter()
                page.mouse.click(*_grain_point(page, *pile.x[g]))
                page.get_by_text(re.compile(rf"grain {g}\b.*\(radius")).first.wait_for()
                times["click"].append(time.perf_counter() - t)
                page.close()
            browser.close()
    finally:
        proc.terminate()
        proc.wait(30)
    js = sum(v for k, v in scripts.items() if k.endswith(".js"))
    times["javascript MB"] = [js / 1e6]
    return times


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("recording", type=Path)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--port", type=int, default=5123)
    args = p.parse_args()
    for name, values in measure(args.recording, args.repeat, args.port).items():
        print(
            f"{name}: median {statistics.median(values):.3f} "
            f"(min {min(values):.3f}, max {max(values):.3f}, n = {len(values)})"
        )


if __name__ == "__main__":
    main()
