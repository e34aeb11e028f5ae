"""``hcs-gym demo`` on a tiny budget: every output file, every table row and column, bad input."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from agents.cli import main
from agents.commands.demo import CRITERIA_SHOWN
from agents.imitation.hcs import HCSAgent
from agents.scripted import PRESETS
from hcs_gym.evaluation import Table
from hcs_gym.similarity_study import held_out_label, model_label

DRIVERS = ("stan", "oliver")
RADII_M = (30.0, 120.0)
SPEEDS_MPS = (15.0,)
STORED_OUTPUT = Path(__file__).parent / "data" / "demo_tiny_output.txt"
"""What the demo fixture prints, through :func:`normalised`."""


def normalised(printed: str, out: Path) -> str:
    """``printed`` with the output directory written ``<out>`` and every wall time ``<t> s``."""
    return re.sub(r"\b\d+(?:\.\d+)? s\b", "<t> s", printed.replace(str(out), "<out>"))


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """The demo with 1 hidden unit, a 2-cell stability grid and 5 s traces: (out dir, printed text)."""
    import contextlib
    import io

    out = tmp_path_factory.mktemp("demo")
    printed = io.StringIO()
    argv = ["demo", "--drivers", *DRIVERS, "--hidden", "1", "--trace-seconds", "5", "--quiet"]
    argv += ["--radii", *map(str, RADII_M), "--speeds", *map(str, SPEEDS_MPS), "--out", str(out)]
    with contextlib.redirect_stdout(printed):
        assert main(argv) == 0
    return out, printed.getvalue()


def test_every_output_file_exists_and_is_printed(demo: tuple[Path, str]) -> None:
    out, printed = demo
    expected = [out / "skill_criteria.csv"]
    for driver in DRIVERS:
        expected += [
            out / "models" / f"{driver}.npz",
            out / f"{driver}_commands.png",
            out / f"{driver}_model_stability.png",
        ]
    for name in ("similarity_matrix.csv", "similarity_matrix.json", "similarity_matrix.png", "fidelity.csv",
                 "model_rollouts.csv", "classification.md", "classification_runs.csv",
                 "classification_sigma.csv", "confusion.png"):  # fmt: skip
        expected.append(out / "similarity" / name)
    for path in expected:
        assert path.is_file() and path.stat().st_size > 0, path
        assert f"  {path}\n" in printed, path
    for picture in [p for p in expected if p.suffix == ".png"]:
        assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_printed_output_is_the_stored_copy(demo: tuple[Path, str]) -> None:
    """Every numbered section prints what it announces, the same values every time."""
    out, printed = demo
    assert normalised(printed, out) == STORED_OUTPUT.read_text(encoding="utf-8")


def test_normalised_masks_wall_times_and_the_output_directory() -> None:
    out = Path("/tmp/pytest-7/demo0")
    printed = f"fit 7.7 s; e_RMS 1.24 mrad\n  {out}/skill_criteria.csv\ndemo done in 20 s\n| 87.2 | 5 |"
    expected = "fit <t> s; e_RMS 1.24 mrad\n  <out>/skill_criteria.csv\ndemo done in <t> s\n| 87.2 | 5 |"
    assert normalised(printed, out) == expected


def test_similarity_matrix_holds_every_driver_and_model(demo: tuple[Path, str]) -> None:
    out, printed = demo
    matrix = json.loads((out / "similarity" / "similarity_matrix.json").read_text())
    labels = [*PRESETS, *map(held_out_label, PRESETS), *map(model_label, DRIVERS)]
    assert sorted(matrix["labels"]) == sorted(labels)
    sigma = np.array(matrix["sigma"])
    assert sigma.shape == (len(labels), len(labels))
    np.testing.assert_allclose(np.diag(sigma), 1.0)
    np.testing.assert_allclose(sigma, sigma.T)
    for label in labels:
        assert label in printed
    fidelity = Table.from_csv(out / "similarity" / "fidelity.csv")
    assert list(fidelity["driver"]) == list(PRESETS)
    own = dict(zip(fidelity["driver"], fidelity["own_model_sigma"], strict=True))
    assert all(np.isfinite(own[d]) for d in DRIVERS)
    assert all(np.isnan(own[d]) for d in PRESETS if d not in DRIVERS)
    runs = Table.from_csv(out / "similarity" / "classification_runs.csv")
    assert len(runs) == 3 * len(PRESETS)  # the 15 held-out runs, 5 drivers x 3 roads


def test_skill_table_has_every_driver_model_and_criterion(demo: tuple[Path, str]) -> None:
    out, printed = demo
    table = Table.from_csv(out / "skill_criteria.csv")
    assert list(table["policy"]) == [*DRIVERS, *map(model_label, DRIVERS)]
    assert list(table.names) == ["policy", *(title for title, _ in CRITERIA_SHOWN)]
    # the drivers replay their recorded test runs: all three completed
    np.testing.assert_array_equal(table["completed"][: len(DRIVERS)], 1.0)
    for title, _ in CRITERIA_SHOWN:
        assert title in printed
    for driver in DRIVERS:
        assert f"{driver}'s HCS model, s-curves:" in printed


def test_saved_models_load_with_the_recipe_representation(demo: tuple[Path, str]) -> None:
    from agents.compare.recipes import preset_representation

    out, _ = demo
    for driver in DRIVERS:
        agent = HCSAgent.load(out / "models" / f"{driver}.npz")
        assert agent.representation == preset_representation(driver)
        assert agent.regressor_.n_hidden_units_ <= 1
        # the recipe's deadband, read off the demonstrations: stan steers continuously, oliver does not
        assert (agent.steer_deadband_rad_ > 0.0) == (PRESETS[driver].steer_deadband_rad > 0.0)


@pytest.mark.parametrize(
    "argv",
    [["--drivers", "nobody"], ["--drivers", "stan", "stan"], ["--radii", "40", "20"], ["--hidden", "-1"],
     ["--trace-seconds", "0"]],
    ids=["unknown-driver", "driver-twice", "radii-decreasing", "hidden-negative", "no-trace"],
)  # fmt: skip
def test_bad_arguments_are_refused_before_any_work(
    argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["demo", *argv, "--out", str(tmp_path / "demo")]) == 2
    assert "hcs-gym demo: error:" in capsys.readouterr().err
    assert not (tmp_path / "demo").exists()
