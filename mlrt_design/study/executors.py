"""Where the chunks run: in this process, in a local process pool, or on a Dask cluster.

All three run the same function (`_chunk.run_chunk`) on the same chunks and hand back each
chunk's table as it finishes, so they give the same rows. Only a few chunks are in flight at a
time (twice the workers), so an interrupted study loses only those and the driver never holds
more than their rows.

Dask is the distributed engine: `DaskExecutor` connects to an existing scheduler and uses its
futures (``Client.submit``, ``as_completed``, ``retries``); a worker that dies is rescheduled by
the scheduler itself. ``distributed`` is imported only when a Dask executor is opened, so the
local pool works without it (install the ``dask`` extra for the rest).
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import hashlib
import importlib
import multiprocessing
import os
import pickle
import shutil
import signal
import tempfile
import uuid
from collections.abc import Iterator, Sequence
from typing import Any

import pyarrow as pa

from mlrt_design._validate import fail, positive, positive_int
from mlrt_design.errors import MlrtInputError
from mlrt_design.study._chunk import run_chunk
from mlrt_design.study.definition import Study

__all__ = [
    "DEFAULT_CONNECT_TIMEOUT",
    "DaskExecutor",
    "Executor",
    "LocalExecutor",
    "SerialExecutor",
    "StudyWorkerError",
    "loopback_cluster",
    "make_executor",
]

#: seconds to wait for a Dask scheduler to answer; with the import and the client's own start,
#: an unreachable address is reported within 15 s
DEFAULT_CONNECT_TIMEOUT = 10.0
#: the environment variable that names a Dask scheduler (as in Dask's own configuration)
SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"


class StudyWorkerError(RuntimeError):
    """Workers kept dying: the retries are used up."""


def _describe(study: Study, chunk: int) -> str:
    r = study.chunk_range(chunk)
    return f"in chunk {chunk} (samples {r.start}–{r.stop - 1}) of the study"


class Executor:
    """The interface: `open`, then `execute` (a generator of finished chunks), then `close`."""

    name = "executor"
    workers = 1

    def open(self) -> None:
        """Connect or start what is needed; errors here are about the executor, not the study."""

    def close(self) -> None:
        """Release what `open` acquired."""

    def execute(self, study: Study, chunks: Sequence[int]) -> Iterator[tuple[int, pa.Table]]:
        """Run `chunks` of `study`; yield (chunk, table) as each finishes, in any order."""
        raise NotImplementedError

    _depth = 0

    def __enter__(self):
        # nested `with` blocks (a caller's around `run_study`'s) open and close only once
        if self._depth == 0:
            self.open()
        self._depth += 1
        return self

    def __exit__(self, *exc) -> None:
        self._depth -= 1
        if self._depth == 0:
            self.close()

    def describe(self) -> str:
        """``"local pool, 2 workers"`` and the like (for the manifest and the CLI)."""
        return f"{self.name}, {self.workers} worker{'s' if self.workers != 1 else ''}"


class SerialExecutor(Executor):
    """Every chunk in this process, one after the other (debugging, and the 1-worker case)."""

    name = "in-process"

    def execute(self, study, chunks):
        for chunk in chunks:
            try:
                table = run_chunk(
                    study.task, study.plan, study.seed, study.chunk_range(chunk), study.chunk_points(chunk)
                )
            except Exception as exc:
                exc.add_note(_describe(study, chunk))
                raise
            yield chunk, table


# --- local process pool ---------------------------------------------------------------------
# the task and plan of the study this worker process runs, unpickled once per study (`_pool_chunk`)
_WORKER: dict[str, Any] = {}


def _init_worker(preload: tuple[str, ...] = ()) -> None:
    # Ctrl-C is the driver's to handle (it stops the pool); a worker would only die noisily
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for name in preload:  # the task's modules, imported while the driver prepares the study
        importlib.import_module(name)


def _started() -> None:
    """A no-op task: one submitted per worker makes the standard pool start its processes now."""


def _stop(pool: cf.ProcessPoolExecutor, *, kill: bool) -> None:
    """Shut the pool down; with `kill`, end its processes now instead of after their chunk."""
    processes = list((getattr(pool, "_processes", None) or {}).values()) if kill else []
    pool.shutdown(wait=not kill, cancel_futures=True)
    for process in processes:
        process.kill()
    for process in processes:
        process.join()


def _pool_chunk(key: str, plan_file: str, seed: int, indices: range, points) -> pa.Table:
    """One chunk in a worker. The study's (task, plan) are read from `plan_file` (pickled) only
    when the worker meets a new study (`key`): a chunk carries the file's name, not the plan (a
    Monte-Carlo plan with its Γ basis is ~70 MB), and what the plan builds in the worker's caches
    (compiled loops, field models) serves every chunk and, in one open executor, the next study."""
    if _WORKER.get("key") != key:
        with open(plan_file, "rb") as handle:
            _WORKER["task"], _WORKER["plan"] = pickle.load(handle)
        _WORKER["key"] = key
    return run_chunk(_WORKER["task"], _WORKER["plan"], seed, indices, points)


class LocalExecutor(Executor):
    """A pool of `workers` processes on this machine.

    The task and the plan are pickled once per study into a temporary file, which each worker
    reads once per study.
    The processes live while the executor is open: studies run inside one ``with executor:``
    block (the calibration's screen and its starts, say) share them, and with them what the
    first study built in each worker; `run_study` alone opens and closes it around one study.
    Processes are started with `start_method` ("spawn" by default: safe with
    the threads that numpy, CasADi and the driver may hold, at the cost of a fresh import per
    worker; the calling script then needs an ``if __name__ == "__main__":`` guard). A worker
    that dies breaks the whole pool in the standard library: the pool is then restarted and the
    chunks in flight are resubmitted, up to `retries` times. Workers ignore Ctrl-C; a study
    stopped early (an error, Ctrl-C) kills them rather than waiting for their chunks, which
    would be lost anyway. `open` starts the processes at once; each imports the modules named
    in `preload` (the task's) before its first chunk, while the caller is still building the
    study.
    """

    name = "local pool"

    def __init__(
        self,
        workers: int | None = None,
        *,
        retries: int = 2,
        start_method: str = "spawn",
        preload: tuple[str, ...] = (),
    ):
        self.workers = (os.cpu_count() or 1) if workers is None else workers
        positive_int("workers", self.workers)
        positive_int("retries", retries, minimum=0)
        if start_method not in multiprocessing.get_all_start_methods():
            fail("start_method", "one of " + ", ".join(multiprocessing.get_all_start_methods()), start_method)
        if isinstance(preload, str) or not all(isinstance(name, str) for name in preload):
            fail("preload", "a tuple of module names", preload)
        self.retries, self.start_method, self.preload = retries, start_method, tuple(preload)
        self._live: cf.ProcessPoolExecutor | None = None

    def _pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(
            self.workers,
            mp_context=multiprocessing.get_context(self.start_method),
            initializer=_init_worker,
            initargs=(self.preload,),
        )

    def open(self) -> None:
        """Start the worker processes now, without waiting for them: they import `preload`
        while the caller builds its study (a Monte-Carlo plan, say), so that the first chunk
        does not wait for a process start and the package's import (~2–3 s per worker)."""
        if self._live is None:
            self._live = self._pool()
            for _ in range(self.workers):  # the standard pool starts a process per submitted task
                self._live.submit(_started)

    def close(self) -> None:
        if self._live is not None:
            pool, self._live = self._live, None
            _stop(pool, kill=False)

    def execute(self, study, chunks):
        try:
            pickle.dumps(study.task)
        except (pickle.PicklingError, AttributeError, TypeError) as exc:
            raise TypeError(
                f"`task` must be a module-level function the worker processes can import; got "
                f"{study.task!r} ({exc})"
            ) from None
        payload = pickle.dumps((study.task, study.plan))
        key = hashlib.sha256(payload).hexdigest()
        folder = tempfile.mkdtemp(prefix="mlrt-study-")
        plan_file = os.path.join(folder, "plan.pickle")
        with open(plan_file, "wb") as handle:
            handle.write(payload)
        del payload
        pending = collections.deque(chunks)
        window = 2 * self.workers
        running: dict[cf.Future, int] = {}
        restarts = 0
        finished = False
        pool, self._live = self._live or self._pool(), None
        try:
            while pending or running:
                broken = False
                while pending and len(running) < window and not broken:
                    chunk = pending[0]
                    try:
                        future = pool.submit(
                            _pool_chunk,
                            key,
                            plan_file,
                            study.seed,
                            study.chunk_range(chunk),
                            study.chunk_points(chunk),
                        )
                    except cf.process.BrokenProcessPool:
                        broken = True
                        break
                    pending.popleft()
                    running[future] = chunk
                if not broken:
                    done, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
                    for future in done:
                        chunk = running.pop(future)
                        try:
                            table = future.result()
                        except cf.process.BrokenProcessPool:
                            broken = True
                            pending.appendleft(chunk)
                            continue
                        except Exception as exc:
                            exc.add_note(_describe(study, chunk))
                            raise
                        yield chunk, table
                if broken:
                    # a worker died: the pool is unusable and what else was in flight is lost
                    # with it; start a new pool and submit those chunks again
                    restarts += 1
                    lost = sorted(running.values())
                    if restarts > self.retries:
                        left = sorted([*lost, *pending])
                        raise StudyWorkerError(
                            f"a local worker died {restarts} times; {len(left)} chunks not done "
                            f"(raise `retries`, or run with workers=1 to see the error)"
                        )
                    pending.extendleft(reversed(lost))
                    running.clear()
                    _stop(pool, kill=True)
                    pool = self._pool()
            finished = True
        finally:
            if finished:
                self._live = pool  # for the next study of this open executor; `close` stops it
            else:
                # stopped early (an error, Ctrl-C, the caller closing us): the chunks in flight
                # are lost anyway, so do not wait for them
                _stop(pool, kill=True)
            shutil.rmtree(folder, ignore_errors=True)  # every worker that ran a chunk has read it


# --- Dask distributed ---------------------------------------------------------------------
def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise MlrtInputError(
            "`--scheduler` needs Dask distributed, which is not installed; got an import error "
            "(install it with: python -m pip install 'mlrt-design[dask]')"
        ) from None
    return distributed


def loopback_cluster(n_workers: int = 2):
    """A `distributed.LocalCluster` of `n_workers` single-threaded worker processes on 127.0.0.1.

    For a study on this machine through Dask (tests, benchmarks, a notebook): no dashboard, and
    the scheduler's HTTP server on a free loopback port (Dask's default 8787 may be taken by
    another cluster). Use it as a context manager; its ``scheduler_address`` goes to
    `DaskExecutor`.
    """
    distributed = _import_distributed()
    return distributed.LocalCluster(
        n_workers=n_workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
        scheduler_kwargs={"dashboard": False},
        worker_dashboard_address=None,
    )


class DaskExecutor(Executor):
    """An existing Dask cluster, by scheduler address (or an already connected `Client`).

    Parameters
    ----------
    address : str, optional
        ``"tcp://host:8786"``; default the ``DASK_SCHEDULER_ADDRESS`` environment variable.
    timeout : float
        Seconds to wait for the scheduler [s]; no answer within it is a `MlrtInputError`.
    retries : int
        Times Dask re-runs a chunk whose task raised (``Client.submit(retries=...)``). A worker
        that dies is not counted: the scheduler reschedules its tasks by itself (up to
        ``distributed.scheduler.allowed-failures`` deaths per task).
    client : distributed.Client, optional
        Use this client instead of connecting (it is not closed here).

    Notes
    -----
    The plan is sent once to every worker (``Client.scatter([plan], broadcast=True)``). A chunk
    that comes back cancelled because a worker died with what it needed (the plan, when the
    broadcast had not reached the others yet, or the chunk's own finished result) runs again, at
    most `retries` + 1 times, on the plan sent again when it ran on the newest one. The task
    is pickled by reference with each chunk, so the workers must be able to import it (and
    mlrt_design). Every worker runs one chunk per thread: start workers with
    ``--nthreads 1`` and one process per core for CPU-bound samples.
    """

    name = "Dask"

    def __init__(
        self,
        address: str | None = None,
        *,
        timeout: float = DEFAULT_CONNECT_TIMEOUT,
        retries: int = 2,
        client=None,
    ):
        positive("timeout", timeout)
        positive_int("retries", retries, minimum=0)
        self.address = address if address is not None else os.environ.get(SCHEDULER_ENV)
        if client is None and not self.address:
            fail(
                "--scheduler",
                f"a Dask scheduler address such as 'tcp://127.0.0.1:8786' (or set {SCHEDULER_ENV})",
                self.address,
            )
        self.timeout, self.retries = timeout, retries
        self._client, self._own_client = client, client is None

    @property
    def client(self):
        if self._client is None:
            self.open()
        return self._client

    @property
    def workers(self) -> int:
        """Threads (task slots) the cluster has now."""
        if self._client is None:
            return 0
        # nthreads() asks the scheduler for every worker (scheduler_info() lists only 5 in some versions)
        return sum(self._client.nthreads().values())

    def open(self) -> None:
        if self._client is not None:
            return
        distributed = _import_distributed()
        _check_address(self.address)
        try:
            self._client = distributed.Client(self.address, timeout=self.timeout, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise MlrtInputError(
                f"`--scheduler` must be the address of a running Dask scheduler; got {self.address!r} "
                f"(no answer within {self.timeout:g} s: {type(exc).__name__})"
            ) from None
        except (ValueError, TypeError) as exc:
            raise _malformed_address(self.address, exc) from None
        self._own_client = True

    def close(self) -> None:
        if self._client is not None and self._own_client:
            self._client.close()
            self._client = None

    def execute(self, study, chunks):
        distributed = _import_distributed()
        client = self.client
        token = uuid.uuid4().hex[:8]
        plans = [self._scatter(study.plan)]
        pending = collections.deque(chunks)
        running: dict[str, int] = {}
        finished = distributed.as_completed(loop=client.loop)

        def submit(chunk: int) -> None:
            future = client.submit(
                run_chunk,
                study.task,
                plans[-1],
                study.seed,
                study.chunk_range(chunk),
                study.chunk_points(chunk),
                key=f"mlrt-study-{token}-chunk-{chunk:06d}-{len(plans)}",
                retries=self.retries,
                pure=False,
            )
            running[future.key] = chunk
            finished.add(future)

        def refill() -> None:
            # twice the cluster's task slots, re-read each time: workers may come and go
            window = max(2, 2 * self.workers)
            while pending and len(running) < window:
                submit(pending.popleft())

        runs_again: collections.Counter[int] = collections.Counter()
        try:
            refill()
            for future in finished:
                chunk = running.pop(future.key)
                try:
                    table = future.result()
                except cf.CancelledError as exc:
                    # not cancelled here: its input, the scattered plan, or its finished result
                    # was lost with a worker that died (the plan before the broadcast reached
                    # the others), and the scheduler forgot the task. The chunk runs again (at
                    # most retries + 1 times), on the plan sent again when it ran on the newest
                    runs_again[chunk] += 1
                    if runs_again[chunk] > self.retries + 1:
                        exc.add_note(_describe(study, chunk))
                        raise
                    if future.key.endswith(f"-{len(plans)}") and len(plans) <= self.retries + 1:
                        plans.append(self._scatter(study.plan))
                    submit(chunk)
                    continue
                except Exception as exc:
                    exc.add_note(_describe(study, chunk))
                    raise
                future.release()
                yield chunk, table
                refill()
        finally:
            futures = list(finished.futures)
            finished.clear()
            if futures:
                client.cancel(futures)
            client.cancel(plans)

    def _scatter(self, plan):
        """The plan sent once to every worker (in a list, so that a dict or list plan is sent as
        one object, not one key per item)."""
        [future] = self.client.scatter([plan], broadcast=True, hash=False)
        return future

    def describe(self) -> str:
        return f"Dask at {self.address or 'client'}, {self.workers} threads"


def _check_address(address: str) -> None:
    """Refuse a malformed scheduler address before a `Client` is made from it.

    A `distributed.Client` whose constructor fails on a malformed address is left half-built,
    and its ``__del__`` then waits 20 s for a loop that never started and prints a traceback;
    parsing the address first gives the one-line error without either.
    """
    from distributed.comm import get_address_host_port, parse_address

    try:
        scheme, _ = parse_address(address, strict=False)
        if scheme in ("tcp", "tls", "ws", "wss"):
            get_address_host_port(address)
    except (ValueError, TypeError) as exc:
        raise _malformed_address(address, exc) from None


def _malformed_address(address: str, exc: Exception) -> MlrtInputError:
    return MlrtInputError(
        f"`--scheduler` must be a Dask scheduler address such as 'tcp://127.0.0.1:8786'; "
        f"got {address!r} ({exc})"
    )


def make_executor(
    workers: int | None = None,
    scheduler: str | None = None,
    *,
    timeout: float | None = None,
    retries: int = 2,
    preload: tuple[str, ...] = (),
) -> Executor:
    """The executor the command line asks for.

    Parameters
    ----------
    workers : int, optional
        Local processes (``--workers``); default the machine's CPUs; 1 runs in this process.
    scheduler : str, optional
        A Dask scheduler address (``--scheduler``); default ``DASK_SCHEDULER_ADDRESS`` when set.
        With one, the study runs on that cluster and `workers` must not be given.
    timeout : float, optional
        Seconds to wait for the scheduler (``--connect-timeout``) [s]; default
        `DEFAULT_CONNECT_TIMEOUT`.
    retries : int
        Re-runs of a chunk whose worker died (local) or whose task raised (Dask).
    preload : tuple[str, ...]
        Modules a local worker imports as it starts (the study's task module: `LocalExecutor.open`).

    Returns
    -------
    Executor
        Not yet opened (a Dask executor connects on `open`).
    """
    if timeout is None:
        timeout = DEFAULT_CONNECT_TIMEOUT
    else:
        positive("--connect-timeout", timeout)
    address = scheduler if scheduler is not None else os.environ.get(SCHEDULER_ENV) or None
    if address:
        if workers is not None:
            source = "--scheduler" if scheduler is not None else SCHEDULER_ENV
            fail(
                "--workers",
                f"omitted when the study runs on a Dask cluster ({source} is {address!r})",
                workers,
            )
        return DaskExecutor(address, timeout=timeout, retries=retries)
    if workers is not None:
        positive_int("workers", workers)
    if workers == 1:
        return SerialExecutor()
    return LocalExecutor(workers, retries=retries, preload=preload)
