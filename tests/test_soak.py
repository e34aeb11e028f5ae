"""A short soak of ``gym.make("HCSDriving-v0")``: 100,000 random-action steps (``experiments/soak.py``'s
:func:`soak`, whose full run is 1,000,000) stay finite and do not grow the process's memory.

The bound: RSS may grow at most 1 MB from step 20,000 to step 100,000 (the first 20,000 steps warm
caches and allocators up). Measured growth on this machine is about 0.03 MB, so the bound is generous;
yet a leak of 13 bytes per step - one small Python object kept per step - would break it.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest

SOAK_FILE = Path(__file__).resolve().parents[1] / "experiments" / "soak.py"
N_STEPS = 100_000
WARM_UP_STEPS = 20_000
MAX_GROWTH_BYTES = 1_000_000


def _soak_module() -> ModuleType:
    """``experiments/soak.py`` (``experiments`` is a folder of scripts, not a package)."""
    spec = importlib.util.spec_from_file_location("experiments_soak", SOAK_FILE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="RSS is read from /proc (Linux)")
def test_100k_random_steps_stay_finite_and_do_not_grow_memory() -> None:
    result = _soak_module().soak(N_STEPS, seed=0)
    assert result.steps == N_STEPS
    assert result.episodes > 0  # episode ends and resets were exercised
    assert result.non_finite_steps == 0
    growth = result.growth_bytes(WARM_UP_STEPS)
    assert growth <= MAX_GROWTH_BYTES, (
        f"RSS grew {growth / 1e6:.2f} MB from step {WARM_UP_STEPS:,} to {N_STEPS:,}"
    )
