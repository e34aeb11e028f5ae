"""Independent jobs as Ray tasks: a local Ray instance by default, a cluster when given its address.

:func:`ray_session` starts a local instance (``address=None``) or joins a running cluster
(``"auto"``, ``"host:6379"``, ``"ray://host:10001"``); a session already open in this process is
reused and left open. :func:`run_tasks` runs ``fn(item)`` for every item as a Ray task of one CPU
and returns one :class:`TaskOutcome` per item, in item order, calling ``on_result`` as each arrives
(so a caller writes results as they come and an interrupted run keeps them); :func:`map_tasks` is
the same for callers that need every value (a RuntimeError naming the first failed item).

Each task runs pinned to ONE thread: ``OMP/MKL/OPENBLAS/NUMBA_NUM_THREADS=1`` in the worker's
environment (Ray's ``runtime_env``, set before the worker imports numpy, numba or torch), BLAS
limited by threadpoolctl and ``torch.set_num_threads(1)`` / ``numba.set_num_threads(1)`` when they
are loaded. Without it every worker's numba kernels and BLAS use every core, and N workers on N
cores oversubscribe the machine N-fold instead of running N times faster.

A task whose worker dies (the process exits or is killed) or whose ``fn`` raises is submitted again,
``retries`` times; then its outcome is failed with the error's text and the other tasks go on.

Ray's temporary files (sockets, logs, spilled objects) go under ``temp_dir``, or the system temp
dir. Ray's unix sockets live at ``<temp dir>/session_<date>_<pid>/sockets/...`` and a socket path may
hold at most 107 bytes, so a ``temp_dir/ray`` longer than that leaves room for (43 characters, up to
47 for a shorter process id: :data:`MAX_TEMP_DIR_CHARS`) is replaced by ``<system temp dir>/hcs-ray``
(with a warning).
"""

from __future__ import annotations

import contextlib
import os
import socket
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

PIN_ENV = {
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}
"""The environment of every task's worker: one thread for OpenMP, MKL, OpenBLAS and numba."""
OBJECT_STORE_BYTES = 128 * 2**20
"""The object store of a local instance, bytes: tasks here pass small items and results."""
SOCKET_PATH_BYTES = 107
"""Longest unix socket path (``sun_path`` holds 108 bytes with the terminating NUL)."""
MAX_TEMP_DIR_CHARS = SOCKET_PATH_BYTES - len(
    "/session_2026-01-01_00-00-00_000000_4194304/sockets/plasma_store"
)
"""Longest temp dir that leaves room for Ray's longest socket path whatever the process id (Linux's
largest, 7 digits): 43 characters; :func:`ray_temp_dir` allows what this process's own id leaves."""
CONNECT_TIMEOUT_S = 3.0
"""How long joining a cluster waits for its address to answer before the error, s."""


@dataclass(frozen=True)
class TaskOutcome:
    """What one task gave: its ``value`` (None when it failed), the ``error`` text of its last attempt
    (None when it succeeded) and the ``attempts`` it took (1 + the retries used)."""

    value: Any
    error: str | None
    attempts: int

    @property
    def ok(self) -> bool:
        """True when the task returned a value."""
        return self.error is None


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ValueError(
            "Ray is not installed: pip install 'hcs-gym[ray]' (or pip install 'ray>=2.9')"
        ) from None
    return ray


def ray_temp_dir(temp_dir: Path | None) -> Path:
    """Where a local instance keeps its files: ``temp_dir/ray``, else ``<system temp>/hcs-ray``; a
    path too long for Ray's sockets (:data:`MAX_TEMP_DIR_CHARS`, plus the digits this process's id
    leaves free) falls back to the latter."""
    fallback = Path(tempfile.gettempdir()) / "hcs-ray"
    if temp_dir is None:
        return fallback
    wanted = Path(temp_dir).resolve() / "ray"
    room = MAX_TEMP_DIR_CHARS + len("4194304") - len(str(os.getpid()))  # the session dir names this pid
    if len(str(wanted)) > room:
        warnings.warn(
            f"Ray's temp dir {wanted} is longer than {room} characters (its socket paths would pass the "
            f"{SOCKET_PATH_BYTES}-byte limit); using {fallback}",
            stacklevel=3,
        )
        return fallback
    return wanted


def _host_port(address: str) -> tuple[str, int] | None:
    """The (host, port) an address names ("auto" resolved as Ray does), None when Ray cannot tell."""
    target = address.removeprefix("ray://")
    if target == "auto":
        try:
            from ray._private.services import canonicalize_bootstrap_address_or_die
        except ImportError:  # a Ray without this helper: leave the lookup to ray.init
            return None
        try:
            target = canonicalize_bootstrap_address_or_die("auto")
        except ConnectionError:
            raise ValueError(
                "--ray-address auto: no running Ray cluster found on this machine; start one with "
                "`ray start --head`, give its host:port, or leave the address out for a local instance"
            ) from None
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(
            f"--ray-address {address!r}: expected 'auto', 'host:port' (e.g. 10.0.0.1:6379) or "
            "'ray://host:10001'"
        )
    return host, int(port)


def _check_reachable(address: str) -> None:
    """ValueError naming ``address`` unless its host answers on its port within the timeout."""
    host_port = _host_port(address)
    if host_port is None:
        return
    try:
        with socket.create_connection(host_port, timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as error:
        raise ValueError(
            f"--ray-address {address!r}: cannot reach {host_port[0]}:{host_port[1]} ({error}); is the "
            "cluster running (`ray start --head` on its head node)? Leave the address out for a local "
            "instance"
        ) from None


def _driver_path() -> str:
    """This process's ``sys.path`` as a ``PYTHONPATH``: a local instance's workers import what the
    driver imports (a worktree's packages, a test module, a script's own functions)."""
    return os.pathsep.join(entry for entry in sys.path if entry and Path(entry).is_dir())


@contextlib.contextmanager
def ray_session(
    address: str | None = None, num_cpus: int | None = None, temp_dir: Path | None = None
) -> Iterator[None]:
    """Ray, initialised for the block (module docstring): ``address`` None or "local" starts a local instance
    with ``num_cpus`` (default all cores), no dashboard, a small object store, its files under
    ``temp_dir`` and its workers importing from this process's ``sys.path``; an address joins that
    cluster (checked to answer first: ValueError naming it). A session already initialised in this
    process is reused and not shut down."""
    ray = _ray()
    if num_cpus is not None and (isinstance(num_cpus, bool) or not isinstance(num_cpus, int) or num_cpus < 1):
        raise ValueError(f"num_cpus must be a whole number >= 1, got {num_cpus!r}")
    if address == "local":
        address = None
    if address is not None:
        if not isinstance(address, str) or not address.strip():
            raise ValueError(
                f"--ray-address must be 'auto', 'host:port' or 'ray://host:port', got {address!r}"
            )
        _check_reachable(address)
    if ray.is_initialized():
        yield
        return
    options: dict[str, Any] = {"log_to_driver": False, "configure_logging": False}
    if address is None:
        directory = ray_temp_dir(temp_dir)
        directory.mkdir(parents=True, exist_ok=True)
        options.update(
            address="local",
            num_cpus=num_cpus,
            include_dashboard=False,
            object_store_memory=OBJECT_STORE_BYTES,
            _temp_dir=str(directory),
            runtime_env={"env_vars": {"PYTHONPATH": _driver_path()}},
        )
    else:
        options["address"] = address
    try:
        ray.init(**options)
    except ConnectionError as error:
        raise ValueError(f"--ray-address {address!r}: {error}") from None
    try:
        yield
    finally:
        ray.shutdown()


def _pinned_call(fn: Callable[[Any], Any], item: Any) -> Any:
    """``fn(item)`` with BLAS, torch and numba held to one thread (module docstring)."""
    os.environ.update(PIN_ENV)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)
    numba = sys.modules.get("numba")
    if numba is not None:
        numba.set_num_threads(1)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return fn(item)


def _error_text(error: BaseException) -> str:
    """One line: the task's own exception (Ray wraps it), or why its worker died."""
    cause = getattr(error, "cause", None)
    shown = cause if isinstance(cause, BaseException) else error
    first = (str(shown).strip().splitlines() or [""])[0]
    return f"{type(shown).__name__}: {first}".rstrip(": ")


def run_tasks(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    *,
    retries: int = 1,
    progress: bool = False,
    desc: str = "",
    on_result: Callable[[int, TaskOutcome], None] | None = None,
) -> list[TaskOutcome]:
    """``fn(item)`` for every item as a one-CPU Ray task on a single thread; the outcomes in item
    order. ``on_result(index, outcome)`` is called as each task ends (in the order they end); a
    failed task (its worker died or ``fn`` raised) is run again up to ``retries`` times, then kept as
    a failed outcome. ``progress`` shows a tqdm bar titled ``desc``. With no Ray session open, a
    local instance (all cores) is started for the call and shut down after it."""
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ValueError(f"retries must be a whole number >= 0, got {retries!r}")
    if not callable(fn):
        raise ValueError(f"fn must be callable, got {fn!r}")
    items = list(items)
    if not items:
        return []
    with ray_session():
        return _run(fn, items, retries, progress, desc, on_result)


def _run(
    fn: Callable[[Any], Any],
    items: list[Any],
    retries: int,
    progress: bool,
    desc: str,
    on_result: Callable[[int, TaskOutcome], None] | None,
) -> list[TaskOutcome]:
    ray = _ray()
    from tqdm.auto import tqdm

    task = ray.remote(_pinned_call).options(
        num_cpus=1, max_retries=0, retry_exceptions=False, runtime_env={"env_vars": PIN_ENV}
    )
    fn_ref = ray.put(fn)
    pending: dict[Any, tuple[int, int]] = {}  # object ref -> (item index, attempt)

    def submit(index: int, attempt: int) -> None:
        pending[task.remote(fn_ref, items[index])] = (index, attempt)

    outcomes: list[TaskOutcome | None] = [None] * len(items)
    for index in range(len(items)):
        submit(index, 1)
    bar = tqdm(total=len(items), desc=desc, unit="task", disable=not progress)
    try:
        while pending:
            [ref], _ = ray.wait(list(pending), num_returns=1)
            index, attempt = pending.pop(ref)
            try:
                outcome = TaskOutcome(ray.get(ref), None, attempt)
            except ray.exceptions.RayError as error:
                if attempt <= retries:
                    submit(index, attempt + 1)
                    continue
                outcome = TaskOutcome(None, _error_text(error), attempt)
            outcomes[index] = outcome
            bar.update(1)
            if on_result is not None:
                on_result(index, outcome)
    finally:
        bar.close()
        for ref in pending:
            ray.cancel(ref, force=True)
    return [outcome for outcome in outcomes if outcome is not None]


def map_tasks(
    fn: Callable[[Any], Any], items: Sequence[Any], *, progress: bool = False, desc: str = ""
) -> list[Any]:
    """The values of :func:`run_tasks` (one retry each), in item order; RuntimeError naming the first
    item that still failed - after every other task has finished."""
    outcomes = run_tasks(fn, items, progress=progress, desc=desc)
    failed = [k for k, outcome in enumerate(outcomes) if not outcome.ok]
    if failed:
        k = failed[0]
        raise RuntimeError(
            f"{desc or 'tasks'}: {len(failed)} of {len(items)} failed on Ray; item {k} after "
            f"{outcomes[k].attempts} attempts: {outcomes[k].error}"
        )
    return [outcome.value for outcome in outcomes]
