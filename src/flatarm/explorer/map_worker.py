"""The explorer's map worker: a process of its own that computes (tf, T) map curves for the server.

Started by :class:`MapWorker` (a new Python that lowers its priority, then runs :func:`serve_jobs`).  It reads
jobs ``(job_id, scenario, ratios)`` pickled on its standard input, answers
``(job_id, ok, curve or message)`` pickled on the standard output it had at
start (anything printed goes to its standard error instead), and exits when
its input closes or its server is gone, however the server ends.

A process rather than :mod:`multiprocessing`: a spawned pool imports the
server's main module again (a script without a ``__main__`` guard then runs
twice), and forking a server that runs threads can deadlock the child.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading
import time
from concurrent.futures import Future
from pathlib import Path

from ..analysis.valley import area_over_time_ratio

#: How much lower the worker runs than the server (``nice``): pages and redraws go first.
WORKER_NICENESS = 10
#: How often (s) the worker looks whether its server is still there.
WATCH_S = 0.5


def compute_curve(scenario, ratios):
    """``(ratios, areas)`` of :func:`flatarm.analysis.valley.area_over_time_ratio`: what a job computes."""

    return ratios, area_over_time_ratio(scenario, ratios)


class MapWorker:
    """The server's side of one worker process: jobs in, futures out.

    Attributes
    ----------
    process : subprocess.Popen
        The worker.
    """

    def __init__(self):

        here = str(Path(__file__).resolve().parents[2])  # the folder holding this flatarm: the worker runs it too
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH")) if p)}
        start = (f"import os; os.nice({WORKER_NICENESS}); from flatarm.explorer.map_worker import serve_jobs; "
                 f"serve_jobs({os.getpid()})")
        self.process = subprocess.Popen([sys.executable, "-c", start], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        env=env)  # lowered before its imports, which take a second too
        self._lock = threading.Lock()
        self._jobs: dict[int, Future] = {}
        self._next = 0
        threading.Thread(target=self._read, daemon=True, name="flatarm-map-results").start()

    @property
    def alive(self) -> bool:
        """The worker runs and takes jobs."""
        return self.process.poll() is None and not self.process.stdin.closed

    def submit(self, scenario, ratios) -> Future:
        """The curve of ``scenario`` at ``ratios`` (N,), as a future."""
        future: Future = Future()
        with self._lock:
            job, self._next = self._next, self._next + 1
            self._jobs[job] = future
            try:
                pickle.dump((job, scenario, ratios), self.process.stdin)
                self.process.stdin.flush()
            except (BrokenPipeError, OSError, ValueError) as exc:  # the worker is gone
                self._jobs.pop(job)
                future.set_exception(RuntimeError(f"the map's worker process stopped ({exc})"))
        return future

    def _read(self) -> None:
        """Resolve futures as the answers come (on a thread of the server); fail the rest when the worker ends."""
        while True:
            try:
                job, ok, payload = pickle.load(self.process.stdout)
            except (EOFError, OSError, pickle.UnpicklingError):
                break
            with self._lock:
                future = self._jobs.pop(job, None)
            if future is not None and ok:
                future.set_result(payload)
            elif future is not None:
                future.set_exception(RuntimeError(payload))
        with self._lock:
            left, self._jobs = list(self._jobs.values()), {}
        for future in left:
            future.set_exception(RuntimeError("the map's worker process stopped"))

    def close(self) -> None:
        """Close the worker's input: it exits once its current job is done."""
        with self._lock:
            self.process.stdin.close()


def _end_with(server_pid: int) -> None:
    """Exit as soon as the server is gone (its pipe closes too, but only once the job at hand is done)."""

    while os.getppid() == server_pid:
        time.sleep(WATCH_S)
    os._exit(0)


def serve_jobs(server_pid: int) -> None:
    """The worker's loop: read jobs on the standard input until it closes, answer on the standard output.

    ``server_pid``: the process that started it (given, not read: the server may be gone before the worker's
    imports are done).
    """
    threading.Thread(target=_end_with, args=(server_pid,), daemon=True, name="flatarm-map-watch").start()
    answers = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # a print anywhere goes to stderr, not into the answers
    jobs = sys.stdin.buffer
    while True:
        try:
            job, scenario, ratios = pickle.load(jobs)
        except EOFError:
            return
        try:
            answer = (job, True, compute_curve(scenario, ratios))
        except Exception as exc:
            answer = (job, False, f"{type(exc).__name__}: {exc}")
        try:
            pickle.dump(answer, answers)
            answers.flush()
        except (BrokenPipeError, OSError):  # the server is gone: nobody to answer
            return

