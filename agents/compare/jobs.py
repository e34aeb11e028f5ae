"""How a comparison runs its independent jobs: one after the other in this process, or as Ray tasks.

A :data:`Runner` maps a one-argument function over items (``run(fn, items, desc)``) and returns the
values in item order. :func:`in_process` runs them here under a tqdm bar; :func:`on_ray` runs each
as a task of :func:`hcs_gym.distributed.map_tasks` (one CPU, one thread, one retry) in the Ray session
:func:`runner` opens - a local instance (``"local"``) or the cluster at an address. The jobs are
independent and each is seeded, so both give the same results.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

Runner = Callable[[Callable[[Any], Any], Sequence[Any], str], list[Any]]
"""``run(fn, items, desc) -> [fn(item) for item in items]``, however it runs them."""


def in_process(progress: bool) -> Runner:
    """Every job in this process, one after the other (a tqdm bar titled ``desc`` when ``progress``)."""

    def run(fn: Callable[[Any], Any], items: Sequence[Any], desc: str) -> list[Any]:
        from tqdm.auto import tqdm

        return [fn(item) for item in tqdm(items, desc=desc, unit="job", disable=not progress)]

    return run


def on_ray(progress: bool) -> Runner:
    """Every job as a Ray task in the open session (or a local instance for the call)."""

    def run(fn: Callable[[Any], Any], items: Sequence[Any], desc: str) -> list[Any]:
        from hcs_gym.distributed import map_tasks

        return map_tasks(fn, items, progress=progress, desc=desc)

    return run


@contextlib.contextmanager
def runner(ray_address: str | None, progress: bool, temp_dir: Path | None = None) -> Iterator[Runner]:
    """:func:`in_process` for ``ray_address`` None; else :func:`on_ray` inside
    :func:`hcs_gym.distributed.ray_session` (``"local"``: a local instance, its files under ``temp_dir``;
    ``"auto"``, ``"host:6379"``, ``"ray://host:10001"``: that cluster)."""
    if ray_address is None:
        yield in_process(progress)
        return
    from hcs_gym.distributed import ray_session

    with ray_session(ray_address, temp_dir=temp_dir):
        yield on_ray(progress)
