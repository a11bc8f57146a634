"""Run independent chunks of work in this process or on a Dask cluster, results in order.

``run_chunks(fn, chunks, executor=...)`` calls ``fn(chunk)`` for every chunk and returns the
results in the order of ``chunks``:

- ``"local"``: in this process, one chunk after the other (a tqdm bar counts chunks);
- ``"dask"`` without ``scheduler``: a ``distributed.LocalCluster`` on this machine's cores
  (one single-threaded worker process per core, or ``workers``), every socket bound to
  127.0.0.1 so nothing leaves the machine; it is closed afterwards;
- ``"dask"`` with ``scheduler="tcp://HOST:8786"``: the chunks go to a running cluster
  (``dask scheduler`` plus ``dask worker tcp://HOST:8786`` on each host).

``fn`` must be a picklable top-level function and the chunks picklable values: Dask workers
import ``fn`` by module name, so they need the same packages installed. Dask is imported only
when ``executor == "dask"``.
"""

from __future__ import annotations

import os
import re
import socket
import sys
from collections.abc import Callable, Sequence
from importlib.util import find_spec
from typing import Any, TypeVar

from .errors import ExecutorError

T = TypeVar("T")
R = TypeVar("R")

EXECUTORS = ("local", "dask")
DASHBOARD_PORT = 8787
#: set in every LocalCluster worker before it imports the work (numba reads it at import)
SINGLE_THREAD_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
                     "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
_SCHEDULER = re.compile(r"^(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):(\d{1,5})$")


def validate(executor: str, scheduler: str | None = None, workers: int | None = None) -> None:
    """Check the options without starting anything (CLIs call this before the work)."""
    if executor not in EXECUTORS:
        raise ExecutorError(f"executor must be one of {list(EXECUTORS)} (got {executor!r})")
    if scheduler is not None:
        if executor != "dask":
            raise ExecutorError(f"scheduler is only used with executor 'dask' "
                                f"(got executor {executor!r}, scheduler {scheduler!r})")
        match = _SCHEDULER.match(scheduler)
        if match is None or not 1 <= int(match.group(3)) <= 65535:
            raise ExecutorError(f"scheduler must look like tcp://HOST:PORT with PORT in "
                                f"[1, 65535], e.g. tcp://10.0.0.5:8786 (got {scheduler!r})")
        if workers is not None:
            raise ExecutorError("workers sets the size of a LocalCluster; with a scheduler the "
                                "cluster's own workers run the chunks (drop workers)")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or not 1 <= workers <= 1024):
        raise ExecutorError(f"workers must be an integer in [1, 1024] (got {workers!r})")


def default_workers(workers: int | None = None) -> int:
    """Worker processes of a LocalCluster: ``workers`` or one per core."""
    return workers if workers is not None else (os.cpu_count() or 1)


def run_chunks(fn: Callable[[T], R], chunks: Sequence[T], executor: str = "local",
               scheduler: str | None = None, workers: int | None = None,
               progress: bool = True, desc: str = "") -> list[R]:
    """``[fn(c) for c in chunks]``, in this process or on Dask (see the module docstring).

    An exception raised by ``fn`` on any chunk is raised here (remaining Dask work is
    cancelled)."""
    validate(executor, scheduler, workers)
    items = list(chunks)
    if executor == "local":
        return _run_local(fn, items, progress, desc)
    return _run_dask(fn, items, scheduler, workers, progress, desc)


def _run_local(fn: Callable[[T], R], items: list[T], progress: bool, desc: str) -> list[R]:
    from arm_controller.progress import progress_bar  # tqdm: imported only here

    out: list[R] = []
    with progress_bar(total=len(items), unit="chunk", desc=desc or None,
                      disable=not progress) as bar:
        for item in items:
            out.append(fn(item))
            bar.update(1)
    return out


def _port_free(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((host, port))
        except OSError:
            return False
    return True


def _http_address() -> str:
    """Where the scheduler's HTTP server (the dashboard, when bokeh is installed) listens:
    127.0.0.1:8787, or a free loopback port when 8787 is taken (another cluster)."""
    port = DASHBOARD_PORT if _port_free("127.0.0.1", DASHBOARD_PORT) else 0
    return f"127.0.0.1:{port}"


def _run_dask(fn: Callable[[T], R], items: list[T], scheduler: str | None,
              workers: int | None, progress: bool, desc: str) -> list[R]:
    from arm_controller.progress import progress_bar  # tqdm: imported only here
    from distributed import Client, LocalCluster, as_completed

    cluster: Any = None
    if scheduler is None:
        n = default_workers(workers)
        # Scheduler, nannies and workers listen on 127.0.0.1 only: no traffic off the machine.
        # One core per worker: the compiled batch kernel (arm_model.fast3, numba prange) would
        # otherwise start a thread per core in every worker and oversubscribe the machine.
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=_http_address(),
                               worker_dashboard_address=None, silence_logs=40,
                               env=dict(SINGLE_THREAD_ENV))
        client = Client(cluster)
        where = f"LocalCluster, {n} worker process(es) on 127.0.0.1"
    else:
        client = Client(scheduler, timeout=30)
        where = f"cluster {scheduler}"
    try:
        # distributed serves the dashboard pages with bokeh; without it there is no link
        link = client.dashboard_link if find_spec("bokeh") is not None else None
        print(f"dask: {where}; dashboard {link or 'off (bokeh is not installed)'}",
              file=sys.stderr)
        futures = client.map(fn, items, pure=False)
        index = {future.key: i for i, future in enumerate(futures)}
        out: list[Any] = [None] * len(items)
        with progress_bar(total=len(items), unit="chunk", desc=desc or None,
                          disable=not progress) as bar:
            try:
                for future in as_completed(futures):
                    out[index[future.key]] = future.result()   # raises the chunk's error
                    bar.update(1)
            except BaseException:
                client.cancel(futures)
                raise
        return out
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
