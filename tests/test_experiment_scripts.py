"""Every script of experiments/ and benchmarks/ imports (its names resolve) without running."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted(p for folder in ("experiments", "benchmarks") for p in (ROOT / folder).glob("*.py"))


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_a_script_imports_and_has_a_main(script: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(script.parent))  # scripts import their siblings by name
    module = importlib.import_module(script.stem)
    try:
        parts_of_robustness = script.stem.startswith("robustness_")  # robustness.py's main runs them
        assert callable(getattr(module, "main", None)) or parts_of_robustness
    finally:
        sys.modules.pop(script.stem, None)
