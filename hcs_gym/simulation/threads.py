"""numba's worker threads, started so that they wait passively between parallel regions."""

from __future__ import annotations

import os

import numba as nb
import numpy as np


@nb.njit(cache=True, parallel=True)
def _touch(x: np.ndarray) -> None:
    """Zero ``x`` in a parallel loop: the cheapest way to make numba start its thread pool."""
    for i in nb.prange(x.shape[0]):
        x[i] = 0.0


def start_worker_threads() -> None:
    """Start numba's worker threads, with GNU OpenMP told to wait passively if nobody said otherwise.

    OpenMP's default is to spin between parallel regions; on a machine whose cores are busy with
    other work (or with PyTorch's threads) the spinning workers steal the time of the working ones
    and a step of 4096 cars became 3-5 times slower in our measurements. ``OMP_WAIT_POLICY=passive``
    is set only while numba's pool starts (the OpenMP runtime reads it when it loads) and removed
    again, so libraries loaded later see the environment unchanged; nothing happens if the pool is
    already running or the variable is set.
    """
    try:
        nb.threading_layer()
        return
    except ValueError:  # not started yet
        pass
    if "OMP_WAIT_POLICY" in os.environ:
        _touch(np.zeros(1))
        return
    os.environ["OMP_WAIT_POLICY"] = "passive"
    try:
        _touch(np.zeros(1))
    finally:
        del os.environ["OMP_WAIT_POLICY"]
