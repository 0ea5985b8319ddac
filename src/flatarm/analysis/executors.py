"""Where study chunks run (serially, in local processes, on a Dask cluster), and who may write a result.

Executors map a function over chunks of grid points and yield each chunk's
results as it finishes; they know nothing of what a point is.  Worker
processes watch their parent and exit when it is gone, so a ``kill -9`` of
the study leaves no orphans.  :class:`OutputLock` keeps two studies from
writing the same result file.  The journal of a result ``R.nc`` is a folder
``R.nc.chunks`` beside it of small files, each the points finished since the
previous one, written atomically: a checkpoint costs the points it adds, not
the whole result, and the result read back is the file and its journal.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import itertools
import multiprocessing as mp
import os
import threading
import time
import zipfile
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np
import psutil

from ..base.errors import FlatarmError, ResultFileError
from ..base.io import atomic_path, read_netcdf

#: How often a worker process checks that its parent is alive (s).
PARENT_POLL_S = 0.25
#: How long to wait for a Dask scheduler given by address (s).
DASK_CONNECT_TIMEOUT_S = 10
#: Chunks kept submitted per worker: enough that no worker waits for the client between two chunks, few enough
#: that the client's memory (its futures, and the task states of a LocalCluster's scheduler, which runs in the client
#: process) does not grow with the study: a million points are 62 500 chunks of 16.
IN_FLIGHT_PER_WORKER = 4
#: Chunk sizes grow until a task lasts an executor's ``task_seconds``, but a task never holds more than the points
#: left over this many times the chunks kept submitted: every worker gets several, and the last ones end together.
MIN_TASKS_PER_SLOT = 4
#: The Dask configuration of a local cluster.  Off: the workers' statistical profiler (their stacks sampled every
#: 10 ms), and the ``MALLOC_TRIM_THRESHOLD_`` the nannies give the workers (64 kB, which also fixes glibc's mmap
#: threshold: the many small arrays of a point then fault fresh pages, 0.7 ms of system time a point, 9 %).  The event
#: loops' ticks and the system and memory monitors at 1-2 s rather than 20-500 ms (memory limits still enforced once a
#: second).  Together 5 % of a core per worker and 3 % in the client, for a dashboard a study does not start (issue 23,
#: BENCHMARKS.md); docs/studies.rst gives the same settings for ``dask worker`` on a cluster.
LOCAL_DASK_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                     "distributed.admin.system-monitor.interval": "2s", "distributed.worker.memory.monitor-interval":
                     "1s", "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}
#: How often a Dask run counts the cluster's worker threads again (s).
WINDOW_REFRESH_S = 5.0
_DONE = object()  # the end of an iterator of chunks


class WorkerLostError(FlatarmError):
    """A worker process died (killed, out of memory) while the study ran; the chunks finished before are kept."""


def _exit_with_parent(parent: int) -> None:
    """Worker initializer: a daemon thread ends this process as soon as ``parent`` is gone."""

    def watch():
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(PARENT_POLL_S)

    threading.Thread(target=watch, name="flatarm-parent-watch", daemon=True).start()


def _timed(func, payload, chunk):
    """``func(payload, chunk)`` and the CPU seconds it took in the thread that ran it (a loaded machine, which
    stretches the wall time, does not shrink the chunks)."""
    start = time.thread_time()
    result = func(payload, chunk)
    return result, time.thread_time() - start


class TaskSizes:
    """Points per task of a run of ``todo`` points: ``first`` (the study's chunk size), grown from the tasks'
    measured durations until a task lasts ``target`` seconds (an executor's cost per task is then a small part of
    it), but never more than the points not yet handed out over ``slots``, so that every worker gets several tasks
    and the last ones, small again, end close together.

    Callable: the size of the next chunk, counted as handed out (see :func:`pending_chunks`).
    """

    def __init__(self, first: int, target: float, todo: int, slots: int):
        self.first, self.grown, self.target, self.left, self.slots = first, first, target, todo, max(slots, 1)

    def __call__(self) -> int:
        size = max(self.first, min(self.grown, self.left // self.slots))
        self.left = max(self.left - size, 0)
        return size

    def measured(self, points: int, seconds: float) -> None:
        """A task of ``points`` points took ``seconds``: grow the size toward ``target`` seconds a task."""
        if self.target and seconds > 0:
            self.grown = max(self.grown, int(self.target * points / seconds) + 1)


class _Executor:
    #: Seconds a task should last at least (0: the chunk size as given).
    task_seconds = 0.0
    #: Chunks kept submitted at once.
    window = 1

    def task_sizes(self, first: int, todo: int) -> TaskSizes:
        """The chunk sizes of a run of ``todo`` points, measured by this executor as its tasks finish; a task at most
        the points left over :data:`MIN_TASKS_PER_SLOT` x window."""
        self.sizes = TaskSizes(first, self.task_seconds, todo, MIN_TASKS_PER_SLOT * self.window)
        return self.sizes

    def _measured(self, chunk, seconds: float) -> None:
        if getattr(self, "sizes", None) is not None:
            self.sizes.measured(len(chunk), seconds)


class _Serial(_Executor):
    def map_chunks(self, func, payload, chunks):
        for chunk in chunks:
            yield func(payload, chunk)

    def close(self):
        """Nothing to release."""


class _Processes(_Executor):
    task_seconds = 0.2  # a task costs the pool about a millisecond (the study pickled, the result back)

    def __init__(self, workers: int):

        self.pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                           initializer=_exit_with_parent, initargs=(os.getpid(),))
        self.window = IN_FLIGHT_PER_WORKER * workers

    def map_chunks(self, func, payload, chunks):
        """Yield each chunk's result as it finishes, keeping :data:`IN_FLIGHT_PER_WORKER` chunks a worker submitted;
        a dead worker raises :class:`WorkerLostError` once every chunk finished before it has been yielded."""

        chunks, pending, lost = iter(chunks), {}, None
        while True:
            while lost is None and len(pending) < self.window:
                chunk = next(chunks, _DONE)
                if chunk is _DONE:
                    break
                try:
                    pending[self.pool.submit(_timed, func, payload, chunk)] = chunk
                except BrokenProcessPool as exc:
                    lost = exc
            if not pending:
                break
            finished, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for fut in finished:
                chunk = pending.pop(fut)
                try:
                    result, seconds = fut.result()
                except BrokenProcessPool as exc:
                    lost = lost or exc
                    continue
                self._measured(chunk, seconds)
                yield result
        if lost is not None:
            raise WorkerLostError("a worker process died (killed, or out of memory)") from lost

    def close(self):
        self.pool.shutdown(cancel_futures=True)


class _Dask(_Executor):
    task_seconds = 1.0  # a task costs the scheduler, the worker and the client a few milliseconds of CPU

    def __init__(self, scheduler: str, workers: int):
        import dask
        from distributed import Client, LocalCluster

        self.cluster = None
        if scheduler == "local":
            with dask.config.set(LOCAL_DASK_CONFIG):  # the nannies hand it to the workers they start
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                            host="127.0.0.1", dashboard_address=None)
            self.client = Client(self.cluster)
            self.client.run(_exit_with_study, os.getpid())
        else:
            try:
                self.client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError, TypeError) as exc:
                raise FlatarmError(f"scheduler = {scheduler!r}: no Dask scheduler answered within "
                                   f"{DASK_CONNECT_TIMEOUT_S} s ({type(exc).__name__}: {exc}); give an address "
                                   "such as tcp://127.0.0.1:8786, or 'local'") from None
        self.window = self._window()

    def map_chunks(self, func, payload, chunks):
        """Yield each chunk's result as it finishes, keeping :data:`IN_FLIGHT_PER_WORKER` chunks a worker thread
        submitted (the threads counted again every :data:`WINDOW_REFRESH_S`, for workers come and go)."""
        from distributed import KilledWorker, as_completed

        payload_future = self.client.scatter(payload, broadcast=True)
        chunks, running, sizes = iter(chunks), as_completed(), {}
        refreshed = time.monotonic()

        def submit(count: int) -> None:
            for chunk in itertools.islice(chunks, max(count, 0)):
                fut = self.client.submit(_timed, func, payload_future, chunk, pure=False)
                sizes[fut.key] = len(chunk)
                running.add(fut)

        submit(self.window)
        for fut in running:
            try:
                result, seconds = fut.result()
            except KilledWorker as exc:  # Dask retries a lost worker's task; this is a task that killed several
                raise WorkerLostError(f"Dask workers died running a chunk: {exc}") from None
            self._measured(range(sizes.pop(fut.key)), seconds)
            del fut  # the scheduler forgets a task once no future holds it
            if time.monotonic() - refreshed > WINDOW_REFRESH_S:
                self.window, refreshed = self._window(), time.monotonic()
            submit(self.window - running.count())
            yield result

    def _window(self) -> int:
        """Chunks to keep submitted: :data:`IN_FLIGHT_PER_WORKER` a worker thread (at least that many)."""
        return IN_FLIGHT_PER_WORKER * max(1, sum(self.client.nthreads().values()))

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


#: The study process a local Dask worker watches (set on the worker by :func:`_exit_with_study`; None elsewhere).
WATCHED_STUDY: int | None = None


def _exit_with_study(study: int) -> None:
    """Run on every local Dask worker: exit as soon as the study process ``study`` is gone.

    The study's LocalCluster runs its nannies in the study process itself, so a worker's parent is the study.  This
    watched the parent's parent instead, and killed the worker's parent (the study, taken for a nanny) once that one
    ended: a study started from a shell that then exited (``nohup``, a closed terminal) was killed with its shell.
    (Dask's workers also exit when their parent's pipe closes; this watch does not depend on it.)
    """
    global WATCHED_STUDY
    WATCHED_STUDY = study

    def watch():
        with contextlib.suppress(psutil.Error):  # gone between the two questions: gone
            while psutil.pid_exists(study) and psutil.Process(study).status() != psutil.STATUS_ZOMBIE:
                time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="flatarm-study-watch", daemon=True).start()


def make_executor(workers: int | None = None, scheduler: str | None = None):
    """Serial (workers = 1), local processes (workers > 1) or Dask (scheduler address or 'local')."""
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise FlatarmError(f"workers = {workers!r} must be an integer in [1, {MAX_WORKERS}]")
    if scheduler:
        return _Dask(scheduler, workers)
    return _Serial() if workers == 1 else _Processes(workers)


#: Most local worker processes.
MAX_WORKERS = 256


class OutputLock:
    """An exclusive lock on a result file: a lock file beside it, held with ``flock`` while writing.

    The operating system releases the lock when the holder dies, also by
    ``kill -9``, so a stale lock file never blocks a resume.

    Raises
    ------
    FlatarmError
        When another process holds the lock.
    """

    def __init__(self, out: str | Path):
        self.path = Path(out).with_name(Path(out).name + ".lock")
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        import fcntl

        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise FlatarmError(f"{self.path.parent}: cannot create the output folder ({exc.strerror})") from None
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise FlatarmError(f"{self.path}: cannot create the lock file ({exc.strerror})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise FlatarmError(f"{self.path.with_suffix('')} is being written by another flatarm process "
                                   f"(lock {self.path}); wait for it to finish or choose another output") from None
            with contextlib.suppress(FileNotFoundError):  # the holder before us may have removed the file
                if os.fstat(fd).st_ino == os.stat(self.path).st_ino:  # lock the one that is there now
                    break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.path)
        os.close(self._fd)
        self._fd = None


# ---------------------------------------------------------------------------
# the journal of a result: the points finished since its last snapshot, one small file a checkpoint

#: The journal of a result ``R.nc`` is the folder ``R.nc.chunks``: files ``<sequence>.npz`` of columns of points.
JOURNAL_SUFFIX = ".chunks"
#: A snapshot (the whole result rewritten, 0.7 s for a million points) comes once the time since the last is this
#: many times what the last took: snapshots then take at most 1 % of the client's time, at any size.
SNAPSHOT_COST_RATIO = 100
#: Most files a journal holds before the next snapshot, whatever its cost: a reader reads every one.
JOURNAL_FILES_MAX = 1000
#: Times :func:`read_result` reads a result whose journal a running study replaced by a snapshot meanwhile.
JOURNAL_READ_ATTEMPTS = 5
#: The columns every journal file holds besides the outputs: flat grid indices, status and message of each point.
JOURNAL_KEYS = ("index", "status", "message")


def journal_folder(out: str | Path) -> Path:
    """The folder of the journal of the result ``out``."""
    return Path(out).with_name(Path(out).name + JOURNAL_SUFFIX)


def journal_files(out: str | Path) -> list[Path]:
    """The journal's files of the result ``out``, in the order they were written (none if it has no journal)."""
    folder = journal_folder(out)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.suffix == ".npz" and p.stem.isdigit())


def write_journal(out: str | Path, sequence: int, fingerprint: str, columns: dict) -> Path:
    """Write one journal file of ``out`` atomically: ``columns`` (name -> array, one row a point) and the study's
    ``fingerprint`` (a journal is read only onto the result of its own study)."""


    path = journal_folder(out) / f"{sequence:09d}.npz"
    with atomic_path(path) as tmp, open(tmp, "wb") as stream:
        np.savez(stream, fingerprint=np.array(fingerprint), **columns)
    return path


def read_journal(path: Path, fingerprint: str | None) -> dict:
    """One journal file's columns (name -> array), checked whole (zip CRCs) and of the study ``fingerprint``.

    Raises
    ------
    FileNotFoundError
        The file went away (a snapshot of the result taken meanwhile holds its points).
    ResultFileError
        The file is damaged, or holds points of another study; it is left as it is.
    """



    try:
        with open(path, "rb") as stream, np.load(stream, allow_pickle=False) as data:  # closed also when damaged
            columns = {name: data[name] for name in data.files}
        problem = None
        if str(columns.pop("fingerprint", "")) != fingerprint:
            problem = "its points are of another study than the result's"
        elif not set(JOURNAL_KEYS) <= set(columns) or len({len(v) for v in columns.values()}) != 1:
            problem = f"it lacks the columns {list(JOURNAL_KEYS)} of equal length"
    except FileNotFoundError:
        raise
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        problem = " ".join(f"{type(exc).__name__}: {exc}".split())[:200]
    if problem:
        result = path.parent.with_name(path.parent.name.removesuffix(JOURNAL_SUFFIX))
        raise ResultFileError(f"{path} is damaged or not a journal of {result} ({problem}); it was left untouched: "
                              f"move it away (mv {path} {path}.damaged) and resume the study: its points are "
                              "evaluated again")
    return columns


def remove_journal(paths) -> None:
    """Remove journal files (their points are in a snapshot of the result now), and the folder once empty."""
    folders = set()
    for path in paths:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
        folders.add(path.parent)
    for folder in folders:
        with contextlib.suppress(OSError):  # not empty: a newer file of the journal
            folder.rmdir()


def store_columns(ds, columns: dict) -> None:
    """Store a chunk's columns (:data:`JOURNAL_KEYS` and outputs, one row a point) into the result ``ds``, at once."""

    where = np.unravel_index(np.asarray(columns["index"], dtype=np.int64), ds["status"].shape)
    for name, values in columns.items():
        if name == "message":
            ds[name].values[where] = np.asarray(values, dtype=str).astype(object)  # Python strings, as a point gives
        elif name != "index":
            ds[name].values[where] = values


def replay_journal(ds, out: str | Path) -> None:
    """Store the points of the journal of ``out`` into ``ds`` (its snapshot, read), checked against its study."""
    for path in journal_files(out):
        store_columns(ds, read_journal(path, ds.attrs.get("study_fingerprint")))


def read_result(path: str | Path):
    """A result (NetCDF, :func:`flatarm.base.io.read_netcdf`) read fully into memory, with the points of its journal
    stored into it; read again should a running study replace the journal by a snapshot meanwhile."""

    for attempt in range(JOURNAL_READ_ATTEMPTS):
        ds = read_netcdf(path)
        if "message" in ds:  # NetCDF hands strings back fixed-width; a resumed study must not cut new messages
            ds["message"] = ds["message"].astype(object)
        try:
            replay_journal(ds, path)
            return ds
        except FileNotFoundError:  # a snapshot taken meanwhile holds the journal's points: read it
            if attempt == JOURNAL_READ_ATTEMPTS - 1:
                raise


def pending_chunks(status, size, block: int = 1 << 16):
    """Chunks (int64 arrays of flat indices) of the points of ``status`` (flat) still pending (0), of ``size()``
    points each (an int, or a callable such as :class:`TaskSizes` asked before every chunk), found a block at a
    time: no array of every pending index, however many points."""

    size = size if callable(size) else (lambda n=int(size): n)
    carry, start = np.empty(0, dtype=np.int64), 0
    while True:
        n = size()
        while len(carry) < n and start < status.size:
            carry = np.concatenate([carry, start + np.flatnonzero(status[start:start + block] == 0)])
            start += block
        if not len(carry):
            return
        chunk, carry = carry[:n], carry[n:]
        yield chunk


class Checkpoints:
    """When a running study writes its result ``out``: journal files often, the whole file (a snapshot) seldom.

    Finished chunks go into the journal at most every ``write_every`` seconds (a file of the points since the last
    one: a cost of the points, not of the study).  The whole result is rewritten (``write(ds, out)``, atomically)
    and the journal files it holds removed once the time since the last snapshot is :data:`SNAPSHOT_COST_RATIO`
    times what that snapshot took (snapshots take at most 1 / ratio of the client's time at any size), or once the
    journal holds :data:`JOURNAL_FILES_MAX` files (every reader reads them all).
    """

    def __init__(self, ds, out: str | Path, write, write_every: float):
        self.ds, self.out, self.write, self.write_every = ds, Path(out), write, write_every
        self.buffer: list[dict] = []
        self.sequence = self.journaled = 0
        self.last_journal = self.last_snapshot = time.monotonic()
        self.snapshot_cost = 0.0

    def add(self, columns: dict) -> None:
        """A chunk stored in ``ds``: journal it, or snapshot the result, if their time has come."""
        self.buffer.append(columns)
        now = time.monotonic()
        if now - self.last_journal < self.write_every:
            return
        due = now - self.last_snapshot >= max(self.write_every, SNAPSHOT_COST_RATIO * self.snapshot_cost)
        if due or self.journaled >= JOURNAL_FILES_MAX:
            self.snapshot()
        else:

            merged = {k: np.concatenate([c[k] for c in self.buffer]) for k in self.buffer[0]}
            write_journal(self.out, self.sequence, self.ds.attrs["study_fingerprint"], merged)
            self.sequence, self.journaled, self.buffer = self.sequence + 1, self.journaled + 1, []
            self.last_journal = time.monotonic()

    def snapshot(self) -> None:
        """Rewrite the whole result (every point stored so far), then remove the journal files it makes redundant."""
        start = time.monotonic()
        held = journal_files(self.out)
        self.write(self.ds, self.out)
        remove_journal(held)
        self.buffer, self.journaled, self.last_journal = [], 0, time.monotonic()
        self.last_snapshot, self.snapshot_cost = self.last_journal, self.last_journal - start


__all__ = [
    "MAX_WORKERS",
    "Checkpoints",
    "OutputLock",
    "TaskSizes",
    "WorkerLostError",
    "journal_files",
    "journal_folder",
    "make_executor",
    "pending_chunks",
    "read_journal",
    "read_result",
    "remove_journal",
    "replay_journal",
    "store_columns",
    "write_journal",
]
