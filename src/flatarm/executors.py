"""Where study chunks run (serially, in local processes, on a Dask cluster), and who may write a result.

Executors map a function over chunks of grid points and yield each chunk's
results as it finishes; they know nothing of what a point is.  Worker
processes watch their parent and exit when it is gone, so a ``kill -9`` of
the study leaves no orphans.  :class:`OutputLock` keeps two studies from
writing the same result file.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from pathlib import Path

from .errors import FlatarmError

#: How often a worker process checks that its parent is alive (s).
PARENT_POLL_S = 0.25
#: How long to wait for a Dask scheduler given by address (s).
DASK_CONNECT_TIMEOUT_S = 10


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


class _Serial:
    def map_chunks(self, func, payload, chunks):
        for chunk in chunks:
            yield func(payload, chunk)

    def close(self):
        """Nothing to release."""


class _Processes:
    def __init__(self, workers: int):
        import concurrent.futures as cf
        import multiprocessing as mp

        self.pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                           initializer=_exit_with_parent, initargs=(os.getpid(),))

    def map_chunks(self, func, payload, chunks):
        """Yield each chunk's result as it finishes; a dead worker raises :class:`WorkerLostError` once every
        chunk finished before it has been yielded."""
        import concurrent.futures as cf
        from concurrent.futures.process import BrokenProcessPool

        futures = [self.pool.submit(func, payload, chunk) for chunk in chunks]
        lost = None
        for fut in cf.as_completed(futures):
            try:
                result = fut.result()
            except BrokenProcessPool as exc:
                lost = lost or exc
                continue
            yield result
        if lost is not None:
            raise WorkerLostError("a worker process died (killed, or out of memory)") from lost

    def close(self):
        self.pool.shutdown(cancel_futures=True)


class _Dask:
    def __init__(self, scheduler: str, workers: int):
        from distributed import Client, LocalCluster

        self.cluster = None
        if scheduler == "local":
            self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address=None)
            self.client = Client(self.cluster)
            self.client.run(_exit_with_parent_of_nanny)
        else:
            try:
                self.client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError, TypeError) as exc:
                raise FlatarmError(f"scheduler = {scheduler!r}: no Dask scheduler answered within "
                                   f"{DASK_CONNECT_TIMEOUT_S} s ({type(exc).__name__}: {exc}); give an address "
                                   "such as tcp://127.0.0.1:8786, or 'local'") from None

    def map_chunks(self, func, payload, chunks):
        from distributed import KilledWorker, as_completed

        payload_future = self.client.scatter(payload, broadcast=True)
        futures = [self.client.submit(func, payload_future, chunk, pure=False) for chunk in chunks]
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except KilledWorker as exc:  # Dask retries a lost worker's task; this is a task that killed several
                raise WorkerLostError(f"Dask workers died running a chunk: {exc}") from None

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _exit_with_parent_of_nanny() -> None:
    """Run on every local Dask worker: exit when the study process (the nanny's parent) is gone."""
    import psutil

    study = psutil.Process(os.getppid()).ppid()

    def watch():
        while psutil.pid_exists(study) and psutil.Process(study).status() != psutil.STATUS_ZOMBIE:
            time.sleep(PARENT_POLL_S)
        for proc in (psutil.Process(os.getppid()), psutil.Process()):  # the nanny, then this worker
            with contextlib.suppress(psutil.Error):
                proc.kill()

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

    def __enter__(self) -> "OutputLock":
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


__all__ = ["make_executor", "OutputLock", "MAX_WORKERS", "WorkerLostError"]
