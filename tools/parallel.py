"""Executors for the workstation tools (local processes, or a Dask cluster given its scheduler) and
the loop that runs a batch of calls over one with progress output."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from typing import TypeVar

from tensegrity_roll.onboard.core.errors import TensegrityError

T = TypeVar("T")


def executor(scheduler: str | None, workers: int) -> tuple[Executor, object | None]:
    """(executor, Dask client or None): `workers` local processes, or the cluster at `scheduler`.
    Shut the executor down, then close the client."""
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise TensegrityError("a Dask scheduler needs the dask extra: "
                                  "pip install 'tensegrity-roll[dask]'") from None  # fmt: skip
        client = Client(scheduler)
        return client.get_executor(), client
    return ProcessPoolExecutor(workers), None


def run_all(function: Callable[..., T], calls: Sequence[tuple], label: str, scheduler: str | None = None,
            workers: int = 2, progress: bool = True, on_result: Callable[[T], None] | None = None) -> list[T]:
    """`function(*args)` for every args tuple of `calls` on `workers` local processes or the Dask
    cluster at `scheduler`; the results in completion order, each passed to `on_result` as it
    arrives (a journal). Progress on a terminal (stderr): "LABEL: done/total, seconds"."""
    began = time.perf_counter()
    pool, client = executor(scheduler, workers)
    results: list[T] = []
    show = progress and sys.stderr.isatty()
    try:
        futures = [pool.submit(function, *args) for args in calls]
        for done, future in enumerate(as_completed(futures), start=1):
            result = future.result()
            results.append(result)
            if on_result is not None:
                on_result(result)
            if show:
                sys.stderr.write(f"\r{label}: {done}/{len(futures)}, {time.perf_counter() - began:6.1f} s")
        if show and futures:
            sys.stderr.write("\n")
    finally:
        pool.shutdown(wait=True)
        if client is not None:
            client.close()
    return results
