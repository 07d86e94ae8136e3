"""The matplotlib set-up every plot of the library shares (files only, no screen).

Plots are drawn cheaply (issue 19: a run's default figures took 5.7 s of a 12 s demo):

- long time series are reduced to their per-pixel envelope (:func:`envelope`: the minimum and
  the maximum of each bucket, in time order), so a one-tick peak is still drawn;
- a figure may be laid out by fixed margins in inches (:func:`margins`) instead of
  ``tight_layout``, which draws every text once more to measure it;
- :func:`run_jobs` (and :func:`draw_all`) runs independent figures in forked worker processes
  where the platform forks (Linux) when asked, one after another otherwise;
- :class:`StandbyWorkers` forks its workers before the data exist, so that importing matplotlib
  and warming it up overlap the work that makes the data (``exo-vsa demo`` simulates
  meanwhile).
"""

from __future__ import annotations

import contextlib
import functools
import gc
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.connection import Connection, wait
from pathlib import Path
from types import TracebackType
from typing import Any, cast

import numpy as np

from exo_vsa.files import replace_atomically

#: zlib level of the PNG files :func:`save` writes: 1 (of 0-9) rather than PIL's default 6
#: (a run's ten figures 1.79 -> 1.62 CPU-s, files about 10 % larger; the same pixels).
PNG_COMPRESSION = 1

#: Points kept per line by :func:`envelope`: two per bucket, about one bucket per pixel of a
#: 9-inch figure at 110 dpi.
ENVELOPE_POINTS = 2000


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg (file) backend, imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: Figures built ahead of their data by :func:`prepare_frames`, by :func:`subplots` signature.
_FRAMES: dict[str, list[tuple[Any, Any]]] = {}


def _signature(args: tuple[Any, ...], kwargs: dict[str, Any]) -> str:
    return repr((args, sorted(kwargs.items())))


def subplots(*args: Any, **kwargs: Any) -> tuple[Any, Any]:
    """``pyplot.subplots(*args, **kwargs)``, served from the figures :func:`prepare_frames`
    built ahead when one has this signature (the same calls, made earlier: the same picture)."""
    spare = _FRAMES.get(_signature(args, kwargs))
    if spare:
        return spare.pop()
    return pyplot().subplots(*args, **kwargs)  # type: ignore[no-any-return]


def prepare_frames(shapes: Sequence[tuple[tuple[Any, ...], dict[str, Any]]]) -> None:
    """Build an empty figure for each ``(args, kwargs)`` of :func:`subplots` in ``shapes``,
    which then hands them out: building a figure's axes costs 20-40 ms of a 0.1-0.3 s figure,
    paid ahead of the data (a worker does it while the run is simulated). Drawing them once
    as well would create their ticks too, but costs twice what it saves."""
    for args, kwargs in shapes:
        _FRAMES.setdefault(_signature(args, kwargs), []).append(pyplot().subplots(*args, **kwargs))


def envelope(
    t: np.ndarray, y: np.ndarray, points: int = ENVELOPE_POINTS
) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` of one series (1-D) reduced to about ``points`` samples: each of
    ``points / 2`` buckets keeps its minimum and its maximum, in time order; unchanged when
    short. The drawn line reaches every peak of the full series; a bucket with a NaN also keeps
    its first NaN (a gap in the line), beside its extremes."""
    t, y = np.asarray(t), np.asarray(y)
    size = t.shape[0]
    if size <= points:
        return t, y
    width = -(-2 * size // points)
    buckets = size // width
    head = buckets * width
    block = y[:head].reshape(buckets, width)
    gaps = np.isnan(block)
    start = np.arange(buckets) * width
    low = start + np.argmin(np.where(gaps, np.inf, block), axis=1)
    high = start + np.argmax(np.where(gaps, -np.inf, block), axis=1)
    gap = start + np.argmax(gaps, axis=1)  # a bucket's first NaN (where it has one)
    index = np.concatenate([low, high, gap[gaps.any(axis=1)], np.arange(head, size)])
    index = np.unique(index)  # sorted: time order, a sample once
    return t[index], y[index]


def margins(
    fig: Any,
    left: float = 1.0,
    right: float = 0.25,
    top: float = 0.55,
    bottom: float = 0.55,
    hspace: float = 0.3,
    wspace: float = 0.75,
) -> None:
    """Lay ``fig`` out by fixed margins in inches (no ``tight_layout``): ``left``, ``right``,
    ``top`` (room for the suptitle), ``bottom`` (the x label) [in]; ``hspace`` and ``wspace``
    between axes [in]."""
    width, height = fig.get_size_inches()
    grid = fig.axes[0].get_subplotspec().get_gridspec() if fig.axes else None
    rows, cols = grid.get_geometry() if grid is not None else (1, 1)
    axes_height = (height - top - bottom - (rows - 1) * hspace) / rows
    axes_width = (width - left - right - (cols - 1) * wspace) / cols
    fig.subplots_adjust(
        left=left / width,
        right=1.0 - right / width,
        top=1.0 - top / height,
        bottom=bottom / height,
        hspace=hspace / max(axes_height, 1e-3),
        wspace=wspace / max(axes_width, 1e-3),
    )


def save(fig: Any, path: Path, dpi: int = 110, caption_lines: int = 0, tight: bool = True) -> Path:
    """Lay out, write ``fig`` to ``path`` (PNG) and close it; returns the path.

    Args:
        caption_lines: Lines of caption text placed at the figure's foot (``fig.text`` at
            y = 0.01); the layout leaves that much room below the axes.
        tight: Lay out by ``tight_layout``; False: the figure is already laid out
            (:func:`margins`).
    """
    if tight:
        bottom = min(0.3, caption_lines * 0.13 / max(fig.get_size_inches()[1], 1.0))
        fig.tight_layout(rect=(0, bottom, 1, 1))
    try:  # a stopped worker leaves no half-written picture (exo_vsa.files)
        replace_atomically(
            Path(path),
            lambda handle: fig.savefig(
                handle, dpi=dpi, format="png", pil_kwargs={"compress_level": PNG_COMPRESSION}
            ),
            durable=False,
        )
    finally:
        pyplot().close(fig)
    return Path(path)


#: The jobs of the current :func:`run_jobs` call (read by the forked workers).
_JOBS: Sequence[Callable[[], Any]] = ()


class _Failed:
    """A worker's job raised: its error's type and traceback (always picklable, unlike some
    exceptions whose constructors take more than a message)."""

    def __init__(self, error: BaseException) -> None:
        self.kind = type(error).__name__
        self.text = "".join(traceback.format_exception(error))


def _run(index: int) -> Any:
    return _run_job(_JOBS[index])


def run_jobs(jobs: Sequence[Callable[[], Any]], workers: int = 1) -> list[Any]:
    """Run independent output-writing ``jobs`` (figures, a replay) and return their results in
    job order: one after another (``workers`` 1, the default), or in up to ``workers`` forked
    processes where the platform forks (Linux; ``exo-vsa demo`` uses two). Results travel back
    pickled (paths, small records).

    A job that raises in a worker is run once more here, so that its own (typed) error is
    raised in this process; a worker that dies (a crash, the OOM killer) raises
    ``concurrent.futures.process.BrokenProcessPool``.
    """
    global _JOBS
    count = min(workers, len(jobs))
    if count <= 1 or not _forks():
        return [job() for job in jobs]
    _JOBS = jobs
    try:
        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(count, mp_context=context) as pool:
            results = list(pool.map(_run, range(len(jobs))))
    finally:
        _JOBS = ()
    for index, result in enumerate(results):
        if isinstance(result, _Failed):
            results[index] = jobs[index]()  # raises the job's own error here
            raise RuntimeError(f"job {index} failed in a worker, not here:\n{result.text}")
    return results


def draw_all(jobs: Sequence[Callable[[], list[Path]]], workers: int = 1) -> list[Path]:
    """:func:`run_jobs` of figure-drawing ``jobs`` (each returns the paths it wrote): every
    path, in job order."""
    return [path for paths in run_jobs(jobs, workers) for path in paths]


def _forks() -> bool:
    """Whether worker processes are forked here (Linux), rather than jobs run in turn."""
    return sys.platform.startswith("linux")


class StandbyWorkers:
    """Output-writing worker processes started before the data their jobs need exist.

    Created (a context manager), it forks one worker, which runs ``prepare`` (imports and
    one-time warm-ups: matplotlib, its fonts, mathtext, meshcat) while this process does its own
    work. :meth:`start` then hands over the jobs' inputs: ``make_jobs(*args)`` is pickled once
    and sent to that worker, which builds the jobs, forks the other workers (they inherit its
    warm state and the inputs) and all of them take the jobs in list order (put the costliest
    first). :meth:`results` returns what the jobs returned, in job order; this process is free
    in between (to save its log, say). Where the platform does not fork, or with one worker
    asked for, nothing is forked and :meth:`results` runs the jobs here, one after another.

    Failures: a job that raises in a worker is run once more here, so that its own (typed)
    error is raised in this process (as :func:`run_jobs`); a worker that dies raises
    ``concurrent.futures.process.BrokenProcessPool``. Leaving the block stops every worker
    (they are a process group of their own; the first reaps the others) that was given no jobs
    or whose results were not collected. Pictures are written atomically (:func:`save`), so a
    stopped worker leaves none half-written. If ``os.fork`` fails, nothing is forked.

    Args:
        workers: Worker processes (1: none forked, the jobs run here).
        prepare: Called in the first worker once it is forked (its return value is dropped;
            its errors too: the jobs then fail and raise here).
    """

    def __init__(self, workers: int = 2, prepare: Callable[[], object] | None = None) -> None:
        self.workers = max(1, int(workers))
        self._job_input: tuple[Callable[..., Sequence[Callable[[], Any]]], tuple[Any, ...]] | None
        self._job_input = None
        self._pid: int | None = None
        self._sender: threading.Thread | None = None
        self._inbox: Connection | None = None
        self._outboxes: list[Connection] = []
        self._collected = False
        if self.workers > 1 and _forks():
            self._fork(prepare)

    @property
    def forked(self) -> bool:
        """Whether worker processes were forked (False: :meth:`results` runs the jobs here)."""
        return self._pid is not None

    def _fork(self, prepare: Callable[[], object] | None) -> None:
        context = multiprocessing.get_context("fork")
        counter = context.Value("i", 0)  # the next job to take, shared by every worker
        inbox_reader, inbox = context.Pipe(duplex=False)
        pipes = [context.Pipe(duplex=False) for _ in range(self.workers)]
        # the Python docs' advice for forked workers: the workers' collections then skip (and
        # do not copy-on-write) every object inherited from here (only if the caller froze
        # nothing itself: unfreezing is all or nothing)
        freeze = gc.get_freeze_count() == 0
        if freeze:
            gc.freeze()
        try:
            pid = os.fork()
        except OSError:  # no fork (limits): the jobs will run here, in turn
            for connection in (inbox_reader, inbox, *(end for pipe in pipes for end in pipe)):
                connection.close()
            return
        finally:
            if freeze:
                gc.unfreeze()
        if pid == 0:  # the first worker: never returns into the caller's code
            code = 1
            try:
                os.setpgid(0, 0)  # its own process group: close() stops every worker at once
                inbox.close()
                for reader, _ in pipes:
                    reader.close()
                code = _first_worker(prepare, inbox_reader, [w for _, w in pipes], counter)
            finally:
                os._exit(code)
        with contextlib.suppress(OSError):  # (the child sets it too: whichever runs first)
            os.setpgid(pid, pid)
        inbox_reader.close()
        for _, writer in pipes:
            writer.close()
        self._pid, self._inbox = pid, inbox
        self._outboxes = [reader for reader, _ in pipes]

    def start(self, make_jobs: Callable[..., Sequence[Callable[[], Any]]], *args: Any) -> None:
        """Hand the workers their jobs, ``make_jobs(*args)`` (a module-level function and
        picklable arguments: they are sent to the first worker); returns at once."""
        if self._job_input is not None:
            raise RuntimeError("StandbyWorkers.start was called twice")
        self._job_input = (make_jobs, args)
        if self._inbox is None:
            return
        payload = pickle.dumps(self._job_input, protocol=pickle.HIGHEST_PROTOCOL)
        inbox = self._inbox
        # sent from a thread: a worker still warming up reads it only when it is done
        self._sender = threading.Thread(target=_send_quietly, args=(inbox, payload), daemon=True)
        self._sender.start()

    def results(self) -> list[Any]:
        """What each job returned, in job order (waits for the workers).

        Raises:
            RuntimeError: :meth:`start` was not called first.
            BrokenProcessPool: A worker died before finishing its jobs.
            Exception: A job's own error (it is run again here to raise it).
        """
        if self._job_input is None:
            raise RuntimeError("StandbyWorkers.results needs start() first")
        make_jobs, args = self._job_input
        jobs = make_jobs(*args)
        if not self.forked:
            return [job() for job in jobs]
        try:
            results = self._collect(len(jobs))
        finally:
            self.close()
        for index, result in enumerate(results):
            if isinstance(result, _Failed):
                results[index] = jobs[index]()  # raises the job's own error here
                raise RuntimeError(f"job {index} failed in a worker, not here:\n{result.text}")
        return results

    def _collect(self, count: int) -> list[Any]:
        results: list[Any] = [None] * count
        pending = list(self._outboxes)
        while pending:
            for ready in wait(pending):
                outbox = cast(Connection, ready)
                try:
                    message = outbox.recv()
                except EOFError:
                    raise BrokenProcessPool(
                        "an output worker process died before finishing its jobs"
                    ) from None
                if message is None:  # that worker is done
                    pending.remove(outbox)
                else:
                    index, value = message
                    results[index] = value
        self._collected = True
        return results

    def close(self) -> None:
        """Stop the workers (a worker still preparing, or busy with jobs whose results were not
        collected, is terminated) and reap the first one."""
        pid, self._pid = self._pid, None
        if pid is not None and not self._collected:
            # every worker (their own process group), before the join: a blocked send fails
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(pid, signal.SIGTERM)
        if self._sender is not None:
            self._sender.join()
            self._sender = None
        for connection in [self._inbox, *self._outboxes]:
            if connection is not None:
                connection.close()
        self._inbox, self._outboxes = None, []
        if pid is not None:
            os.waitpid(pid, 0)

    def __enter__(self) -> StandbyWorkers:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.close()


def _send_quietly(connection: Connection, payload: bytes) -> None:
    """Send ``payload``; a worker that died meanwhile is reported by the results' read."""
    with contextlib.suppress(OSError):
        connection.send_bytes(payload)


def _first_worker(
    prepare: Callable[[], object] | None,
    inbox: Connection,
    outboxes: list[Connection],
    counter: Any,
) -> int:
    """The first worker: prepare, wait for the jobs, fork the others, take jobs; exit code.
    On SIGTERM (:meth:`StandbyWorkers.close`) it stops and reaps the workers it forked, then
    exits."""
    children: list[int] = []
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is for the parent, which stops us
    signal.signal(signal.SIGTERM, functools.partial(_stop_workers, children))
    if prepare is not None:
        with contextlib.suppress(Exception):  # the jobs then fail too, and raise in the parent
            prepare()
    gc.freeze()  # what was imported and prepared lives to the end: the jobs' collections skip it
    try:
        make_jobs, args = pickle.loads(inbox.recv_bytes())
    except EOFError:  # the parent closed without jobs
        return 0
    jobs = make_jobs(*args)
    for outbox in outboxes[1:]:
        pid = os.fork()
        if pid == 0:
            code = 1
            try:
                signal.signal(signal.SIGTERM, _exit_on_signal)
                for other in outboxes:
                    if other is not outbox:
                        other.close()
                code = _take_jobs(jobs, counter, outbox)
            finally:
                os._exit(code)
        children.append(pid)
        outbox.close()
    code = _take_jobs(jobs, counter, outboxes[0])
    for pid in children:
        os.waitpid(pid, 0)
    return code


def _stop_workers(children: list[int], signum: int, frame: Any) -> None:
    """The first worker's SIGTERM handler: stop and reap the workers it forked, then exit (by
    ``SystemExit``, so that a file being written removes its temporary, :mod:`exo_vsa.files`)."""
    for pid in children:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGTERM)
    for pid in children:
        with contextlib.suppress(OSError):
            os.waitpid(pid, 0)
    _exit_on_signal(signum, frame)


def _exit_on_signal(signum: int, frame: Any) -> None:
    """A worker's SIGTERM handler: exit by ``SystemExit`` (``finally`` blocks run)."""
    raise SystemExit(128 + signum)


def _take_jobs(jobs: Sequence[Callable[[], Any]], counter: Any, outbox: Connection) -> int:
    """Run the next job not yet taken until none is left, sending ``(index, result)`` (or a
    :class:`_Failed`) for each, then None; exit code."""
    while True:
        with counter.get_lock():
            index = counter.value
            counter.value += 1
        if index >= len(jobs):
            break
        result = _run_job(jobs[index])
        try:
            outbox.send((index, result))
        except (pickle.PicklingError, TypeError, AttributeError) as error:
            outbox.send((index, _Failed(error)))
    outbox.send(None)
    return 0


def _run_job(job: Callable[[], Any]) -> Any:
    try:
        return job()
    except SystemExit:  # the worker is being stopped (:func:`_exit_on_signal`)
        raise
    except BaseException as error:  # noqa: BLE001 - reported to the parent, which raises
        return _Failed(error)


__all__ = [
    "ENVELOPE_POINTS",
    "PNG_COMPRESSION",
    "StandbyWorkers",
    "draw_all",
    "envelope",
    "margins",
    "prepare_frames",
    "pyplot",
    "run_jobs",
    "save",
    "subplots",
]
