"""Running a campaign on dask.distributed: one task per pile, resume, failures listed.

* The cluster: a :class:`distributed.LocalCluster` by default (one worker process per
  core, one thread per worker, so one Taichi runtime with one thread per worker), or
  an existing scheduler by address (``tcp://HOST:8786``), reached within
  ``connect_timeout`` seconds or a :class:`SchedulerUnreachable` error.
* Each task (:func:`run_pile`) starts Taichi with one thread and calls
  ``taichipile.growth.grow(params, recording=path, resume=path.exists())`` on the
  worker. ``resume`` is decided when the task *runs*, so a task retried after its
  worker was killed continues from the last checkpoint, and a rerun of the campaign
  skips complete recordings (``grow`` returns them as they are) and resumes partial
  ones. The recordings must be at the same path on every worker (one machine, or a
  shared filesystem on a cluster).
* The client (this process) is the only writer of the index; it records each task's
  start (from the worker's event), end, seconds and error as they come
  (``as_completed``). A task that raises is marked failed with its error; a worker
  that dies is retried by dask (``distributed.scheduler.allowed-failures``) and, past
  that, the task is failed with ``KilledWorker``. Nothing is hidden.
"""

from __future__ import annotations

import contextlib
import inspect
import io
import logging
import math
import os
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..extras import require
from . import address
from .campaign import Campaign
from .index import CampaignLock, Index
from .logs import WORKER_LOG_LEVEL, quiet_dask

TOPIC = "taichipile-ensemble"
GrowFn = Callable[..., Any]


class SchedulerUnreachable(ConnectionError):
    """No dask scheduler answered at the given address within the connect timeout."""


# --------------------------------------------------------------------------- worker side
def _init_engine(arch: str, threads: int | None) -> str | None:
    """Start this worker's Taichi runtime once, with ``threads`` CPU threads."""
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
    import taichi  # noqa: F401  (imported with the real stdout: it inspects it)

    from ..engine import init  # the engine's guarded ti.init

    kwargs: dict[str, Any] = {"arch": arch}
    if threads is not None and "threads" in inspect.signature(init).parameters:
        kwargs["threads"] = threads
    with contextlib.redirect_stdout(io.StringIO()):  # ti.init prints "[Taichi] Starting on"
        return init(**kwargs)


def _engine_threads() -> int | None:
    """CPU threads of this process's Taichi runtime (None if unknown)."""
    try:
        import taichi as ti

        return int(ti.lang.impl.current_cfg().cpu_max_num_threads)
    except Exception:
        return None


def _emit(msg: dict[str, Any]) -> None:
    """Tell the client about this task (no-op outside a dask worker)."""
    try:
        from distributed import get_worker

        w = get_worker()
    except (ImportError, ValueError):
        return
    with contextlib.suppress(Exception):
        w.log_event(TOPIC, {**msg, "worker": w.address, "pid": os.getpid(), "time": time.time()})


def _count_attempt(path: Path, token: str) -> int:
    """Note this attempt beside the recording and return how many this run has made.

    A worker killed mid-task may die before its "start" event reaches the client, so the
    count lives on the filesystem (written before any work), keyed by the run's token.
    """
    from .._io import open_plain

    marker = Path(str(path) + ".attempts")
    # never through a planted link (O_NOFOLLOW): appending would alter the file it names
    fd = open_plain(marker, os.O_RDWR | os.O_CREAT | os.O_APPEND)
    with open(fd, "a+", encoding="utf-8") as fh:
        fh.write(f"{token} {os.getpid()} {time.time():.3f}\n")
        fh.flush()
        os.fsync(fh.fileno())
        fh.seek(0)
        lines = fh.read().splitlines()
    return sum(1 for line in lines if line.split(" ", 1)[0] == token)


def run_pile(
    spec: dict[str, Any],
    grow: GrowFn | None = None,
    arch: str = "cpu",
    threads: int | None = 1,
    progress_every: float = 5.0,
) -> dict[str, Any]:
    """Grow (or resume, or return) one pile of a campaign; runs on a worker.

    ``spec``: ``name``, ``path`` (absolute recording path), ``params`` (Params JSON).
    ``grow``: the growth function (default :func:`taichipile.growth.grow`); tests inject
    other ones with the same call signature. Taichi is started here with ``threads``
    threads before growing, unless ``grow.uses_engine`` is False (a stand-in that needs
    no engine).
    """
    from ..params import Params

    name, path = spec["name"], Path(spec["path"])
    t_start = time.time()
    _emit({"event": "start", "name": name, "start": t_start})
    params = Params.from_json(spec["params"])
    active = used_threads = None
    if grow is None:
        from ..growth import grow
    if getattr(grow, "uses_engine", True):
        active = _init_engine(arch, threads)
        used_threads = _engine_threads()
    path.parent.mkdir(parents=True, exist_ok=True)
    attempt = _count_attempt(path, spec.get("token", ""))
    resume = path.exists()
    last = [time.monotonic()]

    def progress(ev) -> None:
        now = time.monotonic()
        if now - last[0] >= progress_every:
            last[0] = now
            _emit({"event": "progress", "name": name, "n_done": ev.n_done, "n_total": ev.n_total})

    t0 = time.perf_counter()
    pile = grow(params, recording=path, resume=resume, callback=progress, arch=arch)
    seconds = time.perf_counter() - t0
    if pile.complete:
        with contextlib.suppress(OSError):
            Path(str(path) + ".attempts").unlink()
    return {
        "name": name,
        "seconds": seconds,
        "resumed": resume,
        "attempt": attempt,
        "n": int(pile.n),
        "complete": bool(pile.complete),
        "arch": active,
        "threads": used_threads,
        "pid": os.getpid(),
        "start": t_start,
    }


# --------------------------------------------------------------------------- client side
def connect(
    scheduler: str | None = None,
    workers: int | None = None,
    connect_timeout: float = 5.0,
    quiet_logs: bool = True,
):
    """(client, cluster): a LocalCluster (cluster is not None, close both) or a client of
    the scheduler at ``scheduler`` (cluster is None)."""
    distributed = require("distributed", "ensemble")
    Client, LocalCluster = distributed.Client, distributed.LocalCluster

    if scheduler is not None:
        if workers is not None:
            raise ValueError("--workers applies to the local cluster only, not with --scheduler")
        if not (isinstance(connect_timeout, int | float) and 0 < connect_timeout < math.inf):
            raise ValueError(f"connect_timeout={connect_timeout!r}: expected seconds in (0, inf)")
        try:  # bounded in time, before the client (which hangs or allocates on odd peers)
            address.probe(scheduler, connect_timeout)
        except address.SchedulerAddressError as e:
            raise SchedulerUnreachable(str(e)) from None
        try:
            with quiet_dask(quiet_logs):
                client = Client(scheduler, timeout=connect_timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as e:
            raise SchedulerUnreachable(
                f"no dask scheduler answered at {scheduler} within {connect_timeout:g} s "
                f"({type(e).__name__}: {str(e).splitlines()[0] if str(e) else 'no detail'})"
            ) from None
        return client, None
    n = workers or os.cpu_count() or 1
    if n < 1:
        raise ValueError(f"workers={n!r} is invalid: expected an integer >= 1")
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        # its HTTP server (/health, ...) on a free local port: on distributed's default
        # 8787, taken by another cluster, it warns ("Port 8787 is already in use")
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
        silence_logs=WORKER_LOG_LEVEL if quiet_logs else logging.WARNING,
        env={"ENABLE_TAICHI_HEADER_PRINT": "0"},
    )
    client = Client(cluster, set_as_default=False)
    return client, cluster


def _cost(n: int) -> float:
    """Relative cost of growing a pile of n grains, for the ETA (growth ~ N^1.5)."""
    return float(max(n, 1)) ** 1.5


@dataclass
class Progress:
    """What a live view shows; sent to ``on_update`` after every event."""

    total: int
    done: int = 0
    done_before: int = 0  # complete before this run started (skipped)
    running: dict[str, dict[str, Any]] = field(default_factory=dict)  # name -> event info
    failed: dict[str, str] = field(default_factory=dict)  # name -> error
    started: float = field(default_factory=time.time)
    finished_now: int = 0  # finished in this run
    cost_total: float = 0.0  # of the tasks this run has to do
    cost_done: float = 0.0
    workers: int = 0
    where: str = ""

    @property
    def pending(self) -> int:
        return max(self.total - self.done - len(self.running) - len(self.failed), 0)

    @property
    def elapsed(self) -> float:
        return time.time() - self.started

    @property
    def piles_per_hour(self) -> float | None:
        if self.finished_now == 0 or self.elapsed <= 0:
            return None
        return 3600.0 * self.finished_now / self.elapsed

    @property
    def eta(self) -> float | None:
        """Seconds left, from the cost (~N^1.5) done so far in this run."""
        if self.cost_done <= 0:
            return None
        left = self.cost_total - self.cost_done
        return max(left, 0.0) * self.elapsed / self.cost_done


@dataclass
class RunResult:
    index: Index
    progress: Progress
    interrupted: bool = False

    @property
    def failed(self) -> dict[str, str]:
        return {n: t.error or "" for n, t in self.index.tasks.items() if t.status == "failed"}

    @property
    def ok(self) -> bool:
        return not self.failed and not self.interrupted


def _error_text(exc: BaseException, tb: Any = None) -> str:
    text = f"{type(exc).__name__}: {exc}"
    if type(exc).__name__ == "KilledWorker":
        text += " (the worker died each time it ran this pile: out of memory, or killed)"
    if tb is not None:
        frames = traceback.extract_tb(tb)
        if frames:
            f = frames[-1]
            text += f" [at {Path(f.filename).name}:{f.lineno}]"
    return text


def local_workers(workers: int | None, scheduler: str | None, arch: str) -> int | None:
    """How many workers a local cluster starts: ``workers`` when given; one on a GPU
    (``arch`` other than ``"cpu"``: one GPU, one worker); else None (one per core).

    >>> local_workers(None, None, "cuda"), local_workers(None, None, "cpu")
    (1, None)
    """
    if workers is None and scheduler is None and arch != "cpu":
        return 1
    return workers


def run_campaign(
    campaign: Campaign | None,
    out: str | Path,
    *,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    arch: str = "cpu",
    threads: int | None = 1,
    grow: GrowFn | None = None,
    on_update: Callable[[Progress], None] | None = None,
    connect_timeout: float = 5.0,
    quiet_logs: bool = True,
) -> RunResult:
    """Run (or resume) ``campaign`` in directory ``out``; ``campaign=None`` reruns the
    one stored in ``out``'s index.

    Every task whose recording is not complete is submitted; complete ones are skipped.
    A local cluster (no ``client``, no ``scheduler``) on a GPU (``arch`` other than
    ``"cpu"``) gets one worker unless ``workers`` says otherwise: one GPU, one worker.
    Returns when all tasks have ended (done or failed). Ctrl-C cancels the tasks,
    leaves every finished pile and checkpoint in place, saves the index and re-raises.
    ``quiet_logs``: distributed's own log messages (a "Compute Failed" block per failed
    pile, connection errors while an interrupted run shuts down) are not printed
    (:mod:`.logs`); the failures are in the result and the index.
    """
    with quiet_dask(quiet_logs):
        return _run_campaign(
            campaign,
            out,
            client=client,
            scheduler=scheduler,
            workers=workers,
            arch=arch,
            threads=threads,
            grow=grow,
            on_update=on_update,
            connect_timeout=connect_timeout,
            quiet_logs=quiet_logs,
        )


def _run_campaign(
    campaign: Campaign | None,
    out: str | Path,
    *,
    client,
    scheduler: str | None,
    workers: int | None,
    arch: str,
    threads: int | None,
    grow: GrowFn | None,
    on_update: Callable[[Progress], None] | None,
    connect_timeout: float,
    quiet_logs: bool,
) -> RunResult:
    out = Path(out).resolve()
    if campaign is not None:
        campaign.validate()
    lock = CampaignLock(out)
    lock.acquire()
    own = None
    index = None
    names: list[str] = []
    ended = False
    try:
        index = Index.open(out, campaign)
        names = [t.name for t in (campaign or index.stored_campaign()).tasks()]
        index.refresh(names)
        index.save()
        todo = [n for n in names if index.tasks[n].status != "done"]
        prog = Progress(total=len(names))
        prog.done = prog.done_before = len(names) - len(todo)
        prog.cost_total = sum(_cost(index.tasks[n].task.params.growth.n) for n in todo)
        if not todo:
            ended = True
            return RunResult(index, prog)
        if client is None:
            client, own = connect(
                scheduler, local_workers(workers, scheduler, arch), connect_timeout, quiet_logs
            )
            own = (client, own)
        prog.workers = len(client.scheduler_info(n_workers=-1).get("workers", {}))
        prog.where = scheduler or ("LocalCluster" if own else str(client.scheduler.address))
        result = _run(client, index, todo, prog, grow, arch, threads, on_update)
        ended = True
        return result
    finally:
        if own is not None:
            c, cluster = own
            with contextlib.suppress(Exception):
                c.close()
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close()
        if not ended and index is not None and names:
            # interrupted: with the local workers gone the recordings are final; note
            # how far each pile got (a remote cluster may still be finishing its tasks:
            # the next run reconciles)
            with contextlib.suppress(Exception):
                index.refresh(names)
                index.save()
        lock.release()


MAX_REFETCH = 3  # times a finished task is rerun because its worker died before delivery
LOST_RESULT = (OSError, EOFError, TimeoutError)  # CommClosedError is an OSError subclass


def _run(client, index, todo, prog, grow, arch, threads, on_update) -> RunResult:
    as_completed = require("distributed", "ensemble").as_completed

    lock = threading.Lock()
    starts: dict[str, set[float]] = {}  # attempts seen: start times from events and results
    finished: set[str] = set()

    def notify() -> None:
        if on_update is not None:
            with contextlib.suppress(Exception):
                on_update(prog)

    def on_event(event) -> None:
        _, msg = event
        name = msg.get("name")
        if name not in index.tasks:
            return
        with lock:
            rec = index.tasks[name]
            if msg.get("event") == "start":
                starts.setdefault(name, set()).add(msg.get("start"))
                rec.attempts = len(starts[name])
                if name in finished:  # a late event: the task has already ended
                    return
                rec.status = "running"
                rec.started = msg.get("start")
                rec.worker = msg.get("worker")
                prog.running[name] = {"since": msg.get("start"), "worker": rec.worker}
                # on disk too: `ensemble status` reads the index from another process
                index.save()
            elif msg.get("event") == "progress" and name in prog.running:
                prog.running[name].update(n_done=msg["n_done"], n_total=msg["n_total"])
        notify()

    client.subscribe_topic(TOPIC, on_event)
    token = f"{int(time.time() * 1e3):x}"
    futures = {}
    refetch: dict[str, int] = {}

    def submit(name: str, suffix: str = ""):
        spec = {
            "name": name,
            "path": str(index.recording_path(name)),
            "params": index.tasks[name].task.params.to_json(),
            "token": token,
        }
        fut = client.submit(
            run_pile, spec, grow, arch, threads, key=f"pile-{name}-{token}{suffix}", pure=False
        )
        futures[fut] = name
        return fut

    for name in todo:
        submit(name)
    notify()
    interrupted = False
    try:
        pending = as_completed(list(futures), loop=client.loop)
        for fut in pending:
            name = futures[fut]
            # fetch outside the lock: the event handler runs on the client's loop thread,
            # which result() and exception() need
            ok = fut.status == "finished"
            try:
                res = fut.result() if ok else None
            except LOST_RESULT:
                # the worker that held the finished result died before it was fetched: run
                # the task again (its recording is complete: it returns at once)
                refetch[name] = refetch.get(name, 0) + 1
                if refetch[name] > MAX_REFETCH:
                    raise
                pending.add(submit(name, f"-r{refetch[name]}"))
                continue
            exc, tb = (None, None) if ok else (fut.exception(), fut.traceback())
            with lock:
                rec = index.tasks[name]
                finished.add(name)
                prog.running.pop(name, None)
                rec.finished = time.time()
                if ok:
                    rec.status = "done" if res["complete"] else "failed"
                    rec.error = None if res["complete"] else "grow returned an incomplete pile"
                    rec.seconds = res["seconds"]
                    rec.seconds_total += res["seconds"]
                    rec.resumed = res["resumed"]
                    rec.n_done = res["n"]
                    rec.arch = res.get("arch")
                    rec.threads = res.get("threads")
                    rec.started = res["start"]
                    starts.setdefault(name, set()).add(res["start"])
                    rec.attempts = max(len(starts[name]), int(res.get("attempt", 0)))
                    prog.done += 1
                    prog.finished_now += 1
                    prog.cost_done += _cost(rec.task.params.growth.n)
                else:
                    rec.status = "failed"
                    rec.error = _error_text(exc, tb)
                    if rec.started:
                        rec.seconds = rec.finished - rec.started
                        rec.seconds_total += rec.seconds
                    prog.failed[name] = rec.error
                    prog.cost_done += _cost(rec.task.params.growth.n)
                index.save()
            fut.release()
            notify()
    except BaseException:  # Ctrl-C, SIGTERM (the app's exception) or a client error
        interrupted = True
        with contextlib.suppress(Exception):
            client.cancel(list(futures), force=True)
        raise
    finally:
        with contextlib.suppress(Exception):
            client.unsubscribe_topic(TOPIC)
        with lock:
            for name in list(prog.running):
                if index.tasks[name].status == "running":
                    index.tasks[name].status = "pending"
            index.save()
    return RunResult(index, prog, interrupted)
