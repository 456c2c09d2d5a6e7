"""Executors for the workstation tools: local processes, or a Dask cluster given its scheduler."""

from __future__ import annotations

from concurrent.futures import Executor, ProcessPoolExecutor

from tensegrity_roll.onboard.core.errors import TensegrityError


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
