"""Every program over a table of bad inputs: exit status 2, exactly one line on stderr, no
traceback, and fast (each check happens before Taichi starts or anything grows).

The scheduler cases listen on 127.0.0.1 only; each test server stops by itself (bounded
in accepted connections and in time)."""

from __future__ import annotations

import http.server
import os
import signal
import socket
import stat
import subprocess
import sys
import threading
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
REC = ROOT / "recordings" / "reference_n300_mu1.h5"
READ_ONLY = "/proc/taichipile-test"  # not writable even for root (a chmod'ed dir would be)
SERVER_SECONDS = 600.0  # past the whole table on a loaded machine; then they stop


def _held_until_closed(conn: socket.socket, opened: float, held: list[float]) -> None:
    """Read (and ignore) what the peer sends until it closes; note how long that was."""
    conn.settimeout(SERVER_SECONDS)
    try:
        while conn.recv(4096):
            pass
    except OSError:
        pass
    held.append(time.monotonic() - opened)
    conn.close()


def _silent_listener(stop: threading.Event, held: list[float]) -> int:
    """Accepts connections and never says a word; notes in ``held`` how long each peer
    stayed before closing; stops on ``stop`` or SERVER_SECONDS."""
    srv = socket.create_server(("127.0.0.1", 0))
    srv.settimeout(0.2)

    def loop() -> None:
        end = time.monotonic() + SERVER_SECONDS
        accepted = 0
        while not stop.is_set() and time.monotonic() < end and accepted < 50:
            try:
                conn = srv.accept()[0]
            except OSError:
                continue
            accepted += 1
            args = (conn, time.monotonic(), held)
            threading.Thread(target=_held_until_closed, args=args, daemon=True).start()
        srv.close()

    threading.Thread(target=loop, daemon=True).start()
    return srv.getsockname()[1]


class _Quiet(http.server.BaseHTTPRequestHandler):
    held: list[float] = []  # how long each connection lasted (the server's own clock)

    def handle(self) -> None:
        opened = time.monotonic()
        try:
            super().handle()
        finally:
            self.held.append(time.monotonic() - opened)

    def do_GET(self) -> None:
        self.send_response(200)
        self.end_headers()

    def log_message(self, *args) -> None:
        pass


def _http_server(stop: threading.Event, held: list[float]) -> int:
    """An HTTP server (answers what it is sent, notes in ``held`` how long each
    connection lasted); stops on ``stop`` or SERVER_SECONDS."""
    handler = type("_Timed", (_Quiet,), {"held": held})
    httpd = http.server.HTTPServer(("127.0.0.1", 0), handler)
    httpd.timeout = 0.2

    def loop() -> None:
        end = time.monotonic() + SERVER_SECONDS
        for _ in range(int(SERVER_SECONDS / httpd.timeout)):
            if stop.is_set() or time.monotonic() > end:
                break
            httpd.handle_request()
        httpd.server_close()

    threading.Thread(target=loop, daemon=True).start()
    return httpd.server_address[1]


def _table(tmp: Path, silent: int, http_port: int) -> dict[str, tuple[str, list[str]]]:
    """name -> (program, arguments). Every case must be refused with one line."""
    a_file = tmp / "a_file"
    a_file.write_text("x")
    a_dir = tmp / "a_dir"
    a_dir.mkdir()
    camp = tmp / "camp"
    toml = tmp / "near_2_63.toml"
    toml.write_text("seeds = 4\nseed_start = 9223372036854775806\n[grid]\nmu = [1.0]\n")
    from taichipile.ensemble.campaign import Campaign
    from taichipile.ensemble.index import Index

    Index.open(camp, Campaign.from_cli(["mu=1"], "1")).save()  # a campaign, nothing grown
    # FIFOs where a campaign's files are read: opening one for reading blocks until a
    # writer comes (the old code waited until killed)
    fifo_index, fifo_summary = tmp / "fifo_index", tmp / "fifo_summary"
    fifo_index.mkdir()
    os.mkfifo(fifo_index / "index.json")
    Index.open(fifo_summary, Campaign.from_cli(["mu=1"], "1")).save()
    os.mkfifo(fifo_summary / "summary.h5")
    no_grow = ["--no-grow", "--out", str(tmp / "ff"), "--campaign"]
    sched = ["run", "--grid", "mu=1", "--out", str(tmp / "c"), "--connect-timeout", "2"]
    grow = ["--quiet", "--no-render", "--n", "20", "--out", str(tmp / "g.h5")]
    return {
        "grow g 1e300": ("grow.py", [*grow, "--g", "1e300"]),
        "grow clearance 1e308": ("grow.py", [*grow, "--clearance", "1e308"]),
        "grow noise 1e308": ("grow.py", [*grow, "--noise", "1e308"]),
        "grow g 1 (through the floor)": ("grow.py", [*grow, "--g", "1"]),
        "grow g 100": ("grow.py", [*grow, "--g", "100"]),
        "grow g 1e6": ("grow.py", [*grow, "--g", "1e6"]),
        "grow k-n 1e-4": ("grow.py", [*grow, "--k-n", "1e-4"]),
        "grow clearance 1e6": ("grow.py", [*grow, "--clearance", "1e6"]),
        "grow tol nan": ("grow.py", [*grow, "--tol", "nan"]),
        "grow n 5.0": ("grow.py", ["--n", "5.0", "--out", str(tmp / "g.h5")]),
        "grow out under a file": ("grow.py", ["--n", "5", "--out", str(a_file / "g.h5")]),
        "grow out a directory": ("grow.py", ["--n", "5", "--out", str(a_dir)]),
        "grow out read-only": ("grow.py", ["--n", "5", "--out", f"{READ_ONLY}/g.h5"]),
        "theory phi 1e-10": ("theory.py", ["--phi", "1e-10"]),
        "theory beta 1e308": ("theory.py", ["--beta", "1e308"]),
        "theory N nan": ("theory.py", ["--N", "nan"]),
        "theory plots a file": ("theory.py", ["--plots", str(a_file)]),
        "theory plots read-only": ("theory.py", ["--plots", READ_ONLY]),
        "ensemble seeds 1e20": ("ensemble.py", [*sched[:5], "--seeds", "99999999999999999999"]),
        "ensemble seed_start near 2^63": ("ensemble.py", ["run", str(toml), "--out", str(camp)]),
        "ensemble 20000 seeds, out a file": (
            "ensemble.py",
            ["run", "--grid", "mu=1", "--seeds", "20000", "--out", str(a_file)],
        ),
        "ensemble out read-only": ("ensemble.py", [*sched[:3], "--out", READ_ONLY]),
        "ensemble summary a directory": (
            "ensemble.py",
            ["aggregate", str(camp), "--summary", str(a_dir)],
        ),
        "ensemble summary under a file": (
            "ensemble.py",
            ["aggregate", str(camp), "--summary", str(a_file / "s.h5")],
        ),
        "ensemble summary read-only": (
            "ensemble.py",
            ["aggregate", str(camp), "--summary", f"{READ_ONLY}/s.h5"],
        ),
        "ensemble status, index a fifo": ("ensemble.py", ["status", str(fifo_index)]),
        "ensemble aggregate, index a fifo": ("ensemble.py", ["aggregate", str(fifo_index)]),
        "ensemble resume, index a fifo": ("ensemble.py", ["run", "--out", str(fifo_index)]),
        "ensemble grid, index a fifo": (
            "ensemble.py",
            ["run", "--grid", "mu=1", "--set", "n=20", "--out", str(fifo_index)],
        ),
        "ensemble aggregate, summary a fifo": ("ensemble.py", ["aggregate", str(fifo_summary)]),
        "figures no-grow, index a fifo": ("figures.py", [*no_grow, str(fifo_index)]),
        "figures no-grow, summary a fifo": ("figures.py", [*no_grow, str(fifo_summary)]),
        "figures, index a fifo": (
            "figures.py",
            ["--out", str(tmp / "ff"), "--campaign", str(fifo_index)],
        ),
        "ensemble connect-timeout nan": ("ensemble.py", [*sched[:5], "--connect-timeout", "nan"]),
        "scheduler silent listener": (
            "ensemble.py",
            [*sched, "--scheduler", f"tcp://127.0.0.1:{silent}"],
        ),
        "scheduler http server": (
            "ensemble.py",
            [*sched, "--scheduler", f"tcp://127.0.0.1:{http_port}"],
        ),
        "scheduler tls": ("ensemble.py", [*sched, "--scheduler", "tls://127.0.0.1:8786"]),
        "scheduler ucx": ("ensemble.py", [*sched, "--scheduler", "ucx://127.0.0.1:8786"]),
        "scheduler malformed port": ("ensemble.py", [*sched, "--scheduler", "tcp://127.0.0.1:x"]),
        "scheduler no port": ("ensemble.py", [*sched, "--scheduler", "tcp://127.0.0.1"]),
        "scheduler refused": ("ensemble.py", [*sched, "--scheduler", "tcp://127.0.0.1:1"]),
        "render dpi 1e9": ("render.py", [str(REC), "--scene", "pile", "--dpi", "1e9"]),
        "render dpi nan": ("render.py", [str(REC), "--scene", "pile", "--dpi", "nan"]),
        "render too many pixels": (
            "render.py",
            [str(REC), "--scene", "pile", "--size", "200", "200", "--dpi", "400"],
        ),
        "render out under a file": (
            "render.py",
            [str(REC), "--scene", "pile", "--out", str(a_file / "p.png")],
        ),
        "figures dpi nan": ("figures.py", ["--dpi", "nan"]),
        "figures readings, quick scale": ("figures.py", ["--readings", str(a_file)]),
        "figures readings missing": (
            "figures.py",
            ["--scale", "paper", "--readings", str(tmp / "nothing.csv")],
        ),
        "figures readings a fifo": (
            "figures.py",
            ["--scale", "paper", "--readings", str(fifo_summary / "summary.h5")],
        ),
        "figures two campaigns, growing": (
            "figures.py",
            ["--scale", "paper", "--campaign", str(tmp / "f"), "--campaign", str(tmp / "g")],
        ),
        "figures connect-timeout nan": ("figures.py", ["--connect-timeout", "nan"]),
        "figures connect-timeout inf": ("figures.py", ["--connect-timeout", "inf"]),
        "figures out a file": ("figures.py", ["--out", str(a_file), "--campaign", str(tmp / "f")]),
        "figures out read-only": ("figures.py", ["--out", READ_ONLY, "--campaign", str(tmp / "f")]),
        "figures scheduler silent": (
            "figures.py",
            [
                "--campaign",
                str(tmp / "f"),
                "--out",
                str(tmp / "fo"),
                "--connect-timeout",
                "2",
                "--scheduler",
                f"tcp://127.0.0.1:{silent}",
            ],
        ),
        "figures scheduler refused": (  # the baseline of "figures scheduler silent"
            "figures.py",
            [
                "--campaign",
                str(tmp / "f"),
                "--out",
                str(tmp / "fo"),
                "--connect-timeout",
                "2",
                "--scheduler",
                "tcp://127.0.0.1:1",
            ],
        ),
        "bench scaling n 0": ("bench.py", ["scaling", "--n", "0"]),
        "bench tol nan": ("bench.py", ["tolerance", "--tol", "nan"]),
        "bench solver unknown": ("bench.py", ["scaling", "--solver", "newton"]),
        # the installed console script, one case per subcommand
        "taichipile grow tol nan": ("taichipile", ["grow", *grow, "--tol", "nan"]),
        "taichipile render dpi nan": (
            "taichipile",
            ["render", str(REC), "--scene", "pile", "--dpi", "nan"],
        ),
        "taichipile theory N nan": ("taichipile", ["theory", "--N", "nan"]),
        "taichipile ensemble out read-only": (
            "taichipile",
            ["ensemble", *sched[:3], "--out", READ_ONLY],
        ),
        "taichipile figures dpi nan": ("taichipile", ["figures", "--dpi", "nan"]),
        "taichipile ensemble status, index a fifo": (
            "taichipile",
            ["ensemble", "status", str(fifo_index)],
        ),
        "taichipile bench n 0": ("taichipile", ["bench", "scaling", "--n", "0"]),
        "taichipile export unknown format": (
            "taichipile",
            ["export", str(REC), "--format", "pdb", "--out", str(tmp / "e.pdb")],
        ),
        "taichipile export out exists": (
            "taichipile",
            ["export", str(REC), "--format", "extxyz", "--out", str(a_file)],
        ),
        "taichipile explore port 0": ("taichipile", ["explore", "--port", "0", str(REC)]),
        "taichipile unknown subcommand": ("taichipile", ["grwo"]),
    }


FIFO = "is a FIFO (named pipe), not a regular file"
# what each refusal must name (the parameter, or the path and what is wrong with it)
EXPECT = {
    "grow g 1e300": "g=1e+300 is out of range",
    "grow clearance 1e308": "clearance=1e+308 is out of range",
    "grow noise 1e308": "noise=1e+308 is out of range",
    "grow g 1 (through the floor)": "radii deep",
    "grow g 100": "radii deep",
    "grow g 1e6": "g=1000000.0 is out of range",
    "grow k-n 1e-4": "k_n=0.0001 with g=0.001",
    "grow clearance 1e6": "clearance=1000000.0 is out of range",
    "grow tol nan": "tol=nan is out of range",
    "grow n 5.0": "--n",
    "grow out under a file": "is a file, not a directory",
    "grow out a directory": "is a directory",
    "grow out read-only": "cannot write",
    "theory phi 1e-10": "phi=1e-10 is out of range",
    "theory beta 1e308": "beta=1e+308 is out of range",
    "theory N nan": "--N",
    "theory plots a file": "is a file, expected a directory",
    "theory plots read-only": "cannot write",
    "ensemble seeds 1e20": "seeds=99999999999999999999",
    "ensemble seed_start near 2^63": "2^63",
    "ensemble 20000 seeds, out a file": "is a file, expected a directory",
    "ensemble out read-only": "cannot write",
    "ensemble summary a directory": "is a directory",
    "ensemble summary under a file": "is a file, not a directory",
    "ensemble summary read-only": "cannot write",
    "ensemble status, index a fifo": f"index.json: {FIFO}",
    "ensemble aggregate, index a fifo": f"index.json: {FIFO}",
    "ensemble resume, index a fifo": f"index.json: {FIFO}",
    "ensemble grid, index a fifo": f"index.json: {FIFO}",
    "ensemble aggregate, summary a fifo": f"summary.h5: {FIFO}",
    "figures no-grow, index a fifo": f"index.json: {FIFO}",
    "figures no-grow, summary a fifo": f"summary.h5: {FIFO}",
    "figures, index a fifo": f"index.json: {FIFO}",
    "ensemble connect-timeout nan": "--connect-timeout",
    "scheduler silent listener": "no dask scheduler spoke",
    "scheduler http server": "no dask scheduler spoke",
    "scheduler tls": "tls://",
    "scheduler ucx": "ucx://",
    "scheduler malformed port": "is malformed",
    "scheduler no port": "is malformed",
    "scheduler refused": "no dask scheduler answered",
    "render dpi 1e9": "--dpi",
    "render dpi nan": "--dpi",
    "render too many pixels": "pixels",
    "render out under a file": "is a file, not a directory",
    "figures dpi nan": "--dpi",
    "figures readings, quick scale": "--readings applies to --scale paper only",
    "figures readings missing": "no such file",
    "figures readings a fifo": "FIFO",
    "figures two campaigns, growing": "several campaigns need --scale paper --no-grow",
    "figures connect-timeout nan": "--connect-timeout",
    "figures connect-timeout inf": "--connect-timeout",
    "figures out a file": "is a file, expected a directory",
    "figures out read-only": "cannot write",
    "figures scheduler silent": "no dask scheduler spoke",
    "figures scheduler refused": "no dask scheduler answered",
    "bench scaling n 0": "--n",
    "bench tol nan": "--tol",
    "bench solver unknown": "--solver",
    "taichipile grow tol nan": "tol=nan is out of range",
    "taichipile render dpi nan": "--dpi",
    "taichipile theory N nan": "--N",
    "taichipile ensemble out read-only": "cannot write",
    "taichipile figures dpi nan": "--dpi",
    "taichipile ensemble status, index a fifo": f"index.json: {FIFO}",
    "taichipile bench n 0": "--n",
    "taichipile export unknown format": "--format",
    "taichipile export out exists": "pass --force",
    "taichipile explore port 0": "--port 0",
    "taichipile unknown subcommand": "unknown subcommand 'grwo'",
}


# a case that blocks (a FIFO opened for reading waits for a writer) fails at this limit;
# a loaded machine is slow, not wrong: even there a refusal takes well under a minute
HANG_SECONDS = 300


def _run(program: str, args: list[str], cwd: Path) -> tuple[int | None, str, float]:
    env = {**os.environ, "ENABLE_TAICHI_HEADER_PRINT": "0"}
    t0 = time.monotonic()
    if program == "taichipile":  # the console script installed beside this interpreter
        cmd = [str(Path(sys.executable).parent / "taichipile"), *args]
    else:
        cmd = [sys.executable, str(ROOT / "apps" / program), *args]
    try:
        p = subprocess.run(
            cmd, cwd=cwd, capture_output=True, text=True, timeout=HANG_SECONDS, env=env
        )
    except subprocess.TimeoutExpired:  # this case fails, the others still run
        return None, f"still running after {HANG_SECONDS} s: killed", time.monotonic() - t0
    return p.returncode, p.stderr, time.monotonic() - t0


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    """Every case run once, four at a time (each program starts a fresh interpreter); the
    scheduler cases first, while their servers are surely up."""
    tmp = tmp_path_factory.mktemp("bad")
    stop = threading.Event()
    held: dict[str, list[float]] = {"silent": [], "http": []}
    silent, http_port = _silent_listener(stop, held["silent"]), _http_server(stop, held["http"])
    table = _table(tmp, silent, http_port)
    table = dict(sorted(table.items(), key=lambda kv: "scheduler" not in kv[0]))
    try:
        with ThreadPoolExecutor(4) as pool:
            futures = {k: pool.submit(_run, prog, args, tmp) for k, (prog, args) in table.items()}
            results = {k: f.result() for k, f in futures.items()}
    finally:
        stop.set()
    return results, tmp, held


def _case_names() -> list[str]:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        return list(_table(Path(d), 1, 1))


# the quickest case (an interpreter start and an argparse refusal) on this machine when
# idle; the table's own quickest case, measured in the same run, over it is how much slower
# the machine is now (a laptop running other work is 3-10 times slower)
QUICKEST_IDLE_SECONDS = 1.0


def _slowness(results) -> float:
    """How much slower than idle the machine ran the table: a measured factor >= 1."""
    return max(1.0, min(seconds for _, _, seconds in results.values()) / QUICKEST_IDLE_SECONDS)


@pytest.mark.parametrize("case", _case_names())
def test_bad_input_is_one_line_and_exit_2(outcomes, case):
    results, tmp, _ = outcomes
    rc, err, seconds = results[case]
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, (rc, err[-2000:])
    assert ": error: " in lines[0] and EXPECT[case] in lines[0], lines[0]
    # refused before Taichi starts or anything grows: ~1-10 s idle, scaled by the load
    limit = 40 * _slowness(results)
    assert seconds < limit, f"{case} took {seconds:.1f} s before refusing (limit {limit:.0f} s)"


PROBES = {  # case -> the server it probes
    "scheduler silent listener": "silent",
    "scheduler http server": "http",
    "figures scheduler silent": "silent",
}
# how late a process may wake up from a 2 s timer on a loaded machine, and close: far less
# than distributed's own 30 s connect timeout, which a probe ignoring --connect-timeout
# would wait, and than SERVER_SECONDS, which one waiting on the server would
WAKE_UP_SLACK = 15.0


def test_scheduler_probes_stop_at_the_connect_timeout(outcomes):
    results, _, held = outcomes
    for case in PROBES:
        rc, err, seconds = results[case]
        assert "no dask scheduler spoke within 2 s" in err, err
        # the servers hold a connection open for SERVER_SECONDS: a probe that waited on
        # them rather than on its own timeout would end only when they stop
        assert seconds < SERVER_SECONDS / 2, (case, seconds)
    # each connection as the server saw it, from its accept to the probe's close: the
    # probe's own wait, whatever the load makes the interpreter's start cost
    assert {k: len(v) for k, v in held.items()} == dict(Counter(PROBES.values())), held
    for server, waits in held.items():
        assert all(w < 2 + WAKE_UP_SLACK for w in waits), (server, waits)


def test_nothing_was_written_where_the_output_was_refused(outcomes):
    _, tmp, _ = outcomes
    assert (tmp / "a_file").read_text() == "x"
    assert list((tmp / "a_dir").iterdir()) == []
    assert not (tmp / "g.h5").exists() and not (tmp / "c").exists()
    assert not (tmp / "e.pdb").exists()
    for fifo in (tmp / "fifo_index" / "index.json", tmp / "fifo_summary" / "summary.h5"):
        assert stat.S_ISFIFO(os.lstat(fifo).st_mode), fifo  # refused, never replaced
    assert not (tmp / "ff").exists()


@pytest.mark.parametrize("n, text", [("1", "power model needs S_m"), ("5", "power S_m=0.4933")])
def test_theory_small_N_is_answered(n, text):
    # N = 1 is documented as valid (it was refused naming an internal S_m), N = 5 divided
    # by zero in the power bottom model
    p = subprocess.run(
        [sys.executable, str(ROOT / "apps" / "theory.py"), "--N", n],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0 and p.stderr == "", p.stderr[-2000:]
    assert text in p.stdout


def _wait_until_drawing(pid: int, limit: float = 60.0) -> None:
    """Until the child has loaded matplotlib's Agg renderer (it does so inside main, under
    cli.run), so that the signal lands while images render, however loaded the machine."""
    end = time.monotonic() + limit
    while time.monotonic() < end:
        try:
            if "_backend_agg" in Path(f"/proc/{pid}/maps").read_text():
                time.sleep(0.3)
                return
        except OSError:
            return
        time.sleep(0.05)


def test_ctrl_c_while_an_image_renders_is_one_line_and_130(tmp_path):
    p = subprocess.Popen(
        [
            sys.executable,
            str(ROOT / "apps" / "render.py"),
            str(REC),
            "--scene",
            "chains",
            "--size",
            "40",
            "24",
            "--dpi",
            "300",
            "--out",
            str(tmp_path / "big.png"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_until_drawing(p.pid)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=600)
    assert p.returncode == 130, err[-2000:]
    assert err.strip().splitlines() == ["render.py: interrupted"]
