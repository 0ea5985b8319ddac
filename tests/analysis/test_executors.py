"""Executors: chunks submitted a window at a time, task sizes grown from durations, pending points found lazily."""

import os

import numpy as np
import pytest

import flatarm.analysis.executors as executors
from flatarm.analysis.executors import MIN_TASKS_PER_SLOT, TaskSizes, make_executor, pending_chunks


def _scaled_squares(factor, chunk):
    """A task: module level, so that worker processes can unpickle it."""
    return factor * np.asarray(chunk) ** 2


@pytest.fixture(scope="module")
def local_dask():
    """A local Dask executor started as in a fresh ``flatarm`` process: a nanny of Dask's defaults started earlier
    in the same process (another test's) leaves MALLOC_TRIM_THRESHOLD_ in its environment, which workers inherit."""
    with pytest.MonkeyPatch.context() as patch:
        patch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
        executor = make_executor(2, "local")
        yield executor
        executor.close()


def _lead(executor, chunks: int) -> tuple[list, int]:
    """Map over ``chunks`` chunks of 2 points; the results and the most chunks taken from the iterator ahead of
    the results handed back."""
    taken, results, lead = [], [], 0

    def chunk_source():
        for i in range(chunks):
            taken.append(i)
            yield np.arange(2 * i, 2 * i + 2)

    for result in executor.map_chunks(_scaled_squares, 3, chunk_source()):
        lead = max(lead, len(taken) - len(results))
        results.append(result)
    return results, lead


@pytest.mark.parametrize("kind", ["processes", "dask"])
def test_chunks_are_submitted_a_window_at_a_time(kind, local_dask):
    """Every chunk was submitted at once: a million points, 62 500 futures (and, on a LocalCluster, as many task
    states in the client's scheduler) before the first result."""
    executor = local_dask if kind == "dask" else make_executor(2)
    try:
        results, lead = _lead(executor, 60)
    finally:
        if kind == "processes":
            executor.close()
    assert sorted(np.concatenate(results)) == sorted(3 * np.arange(120) ** 2)
    assert executor.window == 4 * 2  # IN_FLIGHT_PER_WORKER a worker
    assert lead <= executor.window + 1  # the window, and the result being handed back


def test_a_local_cluster_runs_without_profiler_and_malloc_trim(local_dask):
    """Dask's defaults cost 9 % in system time (MALLOC_TRIM_THRESHOLD_ = 64 kB fixes glibc's mmap threshold) and
    5 % of a core per worker (the statistical profiler every 10 ms, ticks every 20 ms)."""
    import dask

    def settings():
        return (os.environ.get("MALLOC_TRIM_THRESHOLD_"), dask.config.get("distributed.worker.profile.enabled"),
                dask.config.get("distributed.admin.tick.interval"))

    assert set(local_dask.client.run(settings).values()) == {(None, False, "1s")}


def test_local_workers_watch_the_study_process(local_dask):
    """The workers watched their parent's parent, taken for the study (the nannies run in the study process itself):
    a study whose shell then exited (nohup, a closed terminal) was killed with it, as the nanny of its workers."""
    assert set(local_dask.client.run(lambda: executors.WATCHED_STUDY).values()) == {os.getpid()}


def test_task_sizes_grow_to_the_target_and_shrink_toward_the_end():
    sizes = TaskSizes(16, 1.0, 10_000, 10)
    assert sizes() == 16
    sizes.measured(16, 0.1)  # 6.25 ms a point: 160 points a second
    assert sizes() == 161
    sizes.measured(161, 4.0)  # a slow task never shrinks the chunks back
    assert sizes() == 161
    handed = 16 + 161 + 161
    taken = []
    while handed + sum(taken) < 10_000:
        taken.append(sizes())
    left = 10_000 - handed - np.cumsum([0] + taken[:-1])
    assert taken == [max(16, min(161, int(n) // 10)) for n in left]  # at most the points left over the slots
    assert taken[-1] == 16 and taken.count(161) > 40
    serial = TaskSizes(16, 0.0, 10_000, 10)  # no target: the study's chunk size as it is
    serial.measured(16, 0.001)
    assert serial() == 16


def test_a_small_study_still_gets_several_tasks_per_worker():
    """The chunks grow to a second a task, but a study of 1000 points on 2 processes keeps 4 tasks per slot."""
    executor = make_executor(2)
    try:
        sizes = executor.task_sizes(16, 1000)
    finally:
        executor.close()
    sizes.measured(16, 1e-3)
    assert sizes() == 1000 // (MIN_TASKS_PER_SLOT * executor.window) == 31


def test_pending_chunks_hold_every_pending_point_once_in_order():
    """Found a block at a time (no array of every pending index), across block ends, in the sizes asked for."""
    status = np.random.default_rng(1).integers(0, 3, 1003).astype(np.int8)
    asked = iter([3, 50, 7, 1] * 1000)
    wanted = []

    def size():
        wanted.append(next(asked))
        return wanted[-1]

    chunks = list(pending_chunks(status, size, block=64))
    np.testing.assert_array_equal(np.concatenate(chunks), np.flatnonzero(status == 0))
    assert [len(c) for c in chunks[:-1]] == wanted[:len(chunks) - 1]
    assert 1 <= len(chunks[-1]) <= wanted[len(chunks) - 1]
    assert [len(c) for c in pending_chunks(status, 100)] == [100, 100, 100, (status == 0).sum() - 300]
    assert list(pending_chunks(np.ones(10, dtype=np.int8), 4)) == []
