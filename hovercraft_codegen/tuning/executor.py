"""Where the tuner's candidates are evaluated: serially, on a Dask scheduler, or on a
local Dask cluster that starts beside the search. The search hands over chunks of work and
reads back where it ran; it never asks what kind of executor it holds.
"""

from __future__ import annotations

import logging
import os
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, Protocol

from ..design import Design, check_argument, integer

__all__ = ["Executor", "Serial", "Scheduler", "LocalStart", "cluster", "chunks", "CHUNK",
           "quiet_dask"]

WORKERS = integer(0, 256)  # local Dask worker processes
CHUNK = 25  # candidates per task, whatever evaluates them: certificates and flights that
# outweigh a task's overhead. Fixed, so that every executor flies the same batches: a
# flight's last bits depend on the batch it is flown in, and the sampler sees them.
Work = Callable[[Design, list], list]  # one chunk of points -> its candidates, in order
Progress = Callable[[int], Any]


def chunks(items: list, size: int | None = None) -> list[list]:
    """`items` in consecutive chunks of `size` (CHUNK)."""
    size = size or CHUNK
    return [items[i:i + size] for i in range(0, len(items), size)]


class Executor(Protocol):
    """Runs chunks of work and says where they ran."""

    budget: int | None  # candidates the search will ask for, when known

    def run(self, work: Work, design: Design, parts: list[list], progress: Progress) -> list:
        """Every chunk's result, concatenated in the chunks' order."""

    @property
    def executor(self) -> str:
        """Where the work ran, for the report."""

    @property
    def note(self) -> str | None:
        """Why the work did not run where the user asked, if it did not."""


class Serial:
    """In this process, one chunk after the other."""

    budget: int | None = None
    executor = "serial"
    note = None

    def run(self, work: Work, design: Design, parts: list[list], progress: Progress) -> list:
        out: list = []
        for part in parts:
            out += work(design, part)
            progress(len(part))
        return out


class Scheduler:
    """On a running Dask scheduler, through its `distributed.Client`."""

    budget: int | None = None
    note = None

    def __init__(self, client: Any):
        self.client = client

    @property
    def executor(self) -> str:
        return f"dask {self.client.scheduler.address}"

    def run(self, work: Work, design: Design, parts: list[list], progress: Progress) -> list:
        from distributed import as_completed

        futures = {self.client.submit(work, design, part, pure=False): i
                   for i, part in enumerate(parts)}
        results: dict[int, list] = {}
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            progress(len(results[futures[future]]))
        return [c for i in sorted(results) for c in results[i]]


class LocalStart:
    """A local Dask cluster that starts in a background thread while the search goes on in
    this process (the certificate screen, the first chunks): this process is one more
    worker, the cluster takes chunks only once it is up, and the chunks it still holds at
    the end are also evaluated here, whichever finishes first counts (the work is
    deterministic, so the result is the serial one). The cluster can then only add
    throughput; what it took is counted and reported."""

    STARTUP_CPU = 3.0  # s of CPU per worker, an estimate: a process, its imports, the tuning
    # step's build; it competes with this process for the cores

    def __init__(self, workers: int, Client: type, LocalCluster: type):
        self.workers, self.on_cluster, self.in_process = workers, 0, 0
        self._client = self._cluster = self.error = self._thread = None
        self._classes, self.budget, self.decision = (Client, LocalCluster), None, None
        self._seconds = self._cpu = 0.0
        self._candidates = 0

    def _start(self) -> None:
        Client, LocalCluster = self._classes

        def start() -> None:
            try:
                self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                             processes=True, dashboard_address=None)
                self._client = Client(self._cluster)
            except Exception as error:  # noqa: BLE001 - the search goes on in process
                self.error = error

        self._thread = threading.Thread(target=start, name="dask-local-start", daemon=True)
        self._thread.start()

    def _decide(self) -> None:
        """Start the cluster only if the work measured here so far says it pays: the spare
        cores (neither this process's threads, measured as CPU per wall second, nor the
        machine's other load) times the remaining work against the workers' start-up."""
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
        per_candidate = self._seconds / max(1, self._candidates)
        remaining = per_candidate * max(0, (self.budget or 0) - self._candidates)
        used = self._cpu / max(self._seconds, 1e-9)
        others = max(0.0, os.getloadavg()[0] - used) if hasattr(os, "getloadavg") else 0.0
        spare = max(0.0, min(cores, self.workers + used) - used - others)
        gain = remaining * spare / (used + spare)
        cost = self.STARTUP_CPU * self.workers / cores
        self.decision = (f"measured {per_candidate * 1e3:.1f} ms per candidate using "
                         f"{used:.2f} cores of {cores} (other load {others:.2f}): the cluster "
                         f"would save ~{gain:.1f} s of the ~{remaining:.1f} s left against "
                         f"~{cost:.1f} s to start its workers")
        if gain > cost:
            self._start()

    def _here(self, work: Work, design: Design, part: list) -> list:
        wall, cpu = time.perf_counter(), time.process_time()
        out = work(design, part)
        self._seconds += time.perf_counter() - wall
        self._cpu += time.process_time() - cpu
        self._candidates += len(part)
        if self.decision is None:
            self._decide()
        return out

    def ready(self) -> Any:
        """The cluster's client once it is up, else None."""
        return None if self._thread is None or self._thread.is_alive() else self._client

    def _submit(self, client: Any, work: Work, design: Design, parts: list[list],
                queue: list[int], pending: dict, results: dict, done: Callable) -> None:
        """Collect the cluster's finished chunks (a failed one goes back to the queue) and
        keep each worker busy, the next chunk left for this process."""
        for future in [f for f in pending if f.done()]:
            i = pending.pop(future)
            if future.status == "finished":
                done(i, future.result(), here=False)
            elif i not in results:  # failed or lost there: done here
                queue.insert(0, i)
        while len(pending) < self.workers and len(queue) > 1:
            i = queue.pop()
            pending[client.submit(work, design, parts[i], pure=False)] = i

    def run(self, work: Work, design: Design, parts: list[list], progress: Progress) -> list:
        results: dict[int, list] = {}
        queue, pending = list(range(len(parts))), {}

        def done(i: int, candidates: list, here: bool) -> None:
            if i not in results:
                results[i] = candidates
                progress(len(candidates))
                self.in_process += here
                self.on_cluster += not here

        while len(results) < len(parts):
            client = self.ready()
            if client is not None:
                self._submit(client, work, design, parts, queue, pending, results, done)
            if queue:
                i = queue.pop(0)
            else:  # only the cluster's chunks are left: the oldest, here as well
                i = min((i for i in pending.values() if i not in results), default=None)
                if i is None:
                    continue
            done(i, self._here(work, design, parts[i]), here=True)
        for future in pending:
            future.cancel()
        return [c for i in sorted(results) for c in results[i]]

    @property
    def executor(self) -> str:
        if self._thread is None:
            return "serial: the local cluster was not started (its note says why)"
        return (f"dask local cluster ({self.workers} workers) beside this process: "
                f"{self.on_cluster} of {self.on_cluster + self.in_process} chunks on the cluster")

    @property
    def note(self) -> str | None:
        if self.on_cluster:
            return None
        why = (f"not started: {self.decision}" if self.ready() is None and not self.error
               else f"it failed: {self.error}" if self.error else
               "it was not up before the work was done here")
        return (f"the local cluster was not used ({why}); the candidates were evaluated "
                "serially in this process")

    def close(self) -> None:
        if self._thread is not None:
            self._thread.join()
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()


@contextmanager
def quiet_dask() -> Iterator[None]:
    """Dask's own log lines and warnings kept off stderr: its loggers here (each has its own
    level), and its worker processes through the environment they start with. What the
    cluster did is reported by the executor's note instead."""
    loggers = [logging.getLogger(name) for name in list(logging.root.manager.loggerDict)
               if name == "distributed" or name.startswith("distributed.")]
    loggers.append(logging.getLogger("distributed"))
    levels = [logger.level for logger in loggers]
    environment = os.environ.get("DASK_LOGGING__DISTRIBUTED")
    os.environ["DASK_LOGGING__DISTRIBUTED"] = "critical"
    for logger in loggers:
        logger.setLevel(logging.CRITICAL + 1)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", module=r"distributed(\.|$)")
            yield
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)
        if environment is None:
            os.environ.pop("DASK_LOGGING__DISTRIBUTED", None)
        else:
            os.environ["DASK_LOGGING__DISTRIBUTED"] = environment


@contextmanager
def cluster(scheduler: str | None = None, workers: int = 2) -> Iterator[Executor]:
    """An executor on the Dask scheduler at `scheduler` if given, else on a local cluster of
    `workers` processes starting beside the search (`LocalStart`); serial for workers = 0
    or without the `distributed` extra."""
    check_argument("workers", workers, WORKERS)
    if scheduler is None and workers == 0:  # serial: distributed is not even imported
        yield Serial()
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        warnings.warn("the optional 'distributed' extra is not installed (pip install "
                      "'hovercraft_codegen[distributed]'); evaluating serially", stacklevel=3)
        yield Serial()
        return
    with quiet_dask():
        if scheduler is not None:
            with Client(scheduler, timeout="10s") as client:
                yield Scheduler(client)
            return
        starting = LocalStart(workers, Client, LocalCluster)
        try:
            yield starting
        finally:
            starting.close()
