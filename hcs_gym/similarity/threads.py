"""Run small BLAS products single-threaded.

The quantiser's products (a few thousand vectors times 128 codewords) are too small to gain from
OpenBLAS's worker threads, and on a busy machine those threads, spinning after each call, take the
cores from the compiled HMM kernels: measured here, LBG and Baum–Welch ran 3–10x slower with the
default thread count while other jobs ran. ``threadpoolctl`` (a dependency of scikit-learn, which
hmmlearn requires) limits the threads for the duration of a block only.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache, wraps
from typing import ParamSpec, TypeVar

from threadpoolctl import ThreadpoolController

P = ParamSpec("P")
R = TypeVar("R")


@cache
def _controller() -> ThreadpoolController:
    return ThreadpoolController()


def single_blas_thread(function: Callable[P, R]) -> Callable[P, R]:
    """Decorator: call ``function`` with BLAS limited to one thread (restored afterwards)."""

    @wraps(function)
    def limited(*args: P.args, **kwargs: P.kwargs) -> R:
        with _controller().limit(limits=1, user_api="blas"):
            return function(*args, **kwargs)

    return limited
