"""hcs_gym.reporting: the Markdown tables, machine line and options the benchmarks and experiments share."""

from __future__ import annotations

import platform
from pathlib import Path

import numpy as np
import pytest

from hcs_gym.reporting import (
    add_out_argument,
    add_roads_arguments,
    add_seed_argument,
    machine_line,
    markdown_table,
    script_parser,
    timed_blocks,
)


def test_markdown_table_pads_and_aligns() -> None:
    text = markdown_table([["a", 1.5], ["longer", 10]], ["name", "x"], align="lr")
    assert text.splitlines() == [
        "| name   |   x |",
        "| ------ | --: |",
        "| a      | 1.5 |",
        "| longer |  10 |",
    ]


def test_markdown_table_checks_its_shape() -> None:
    with pytest.raises(ValueError, match="align"):
        markdown_table([["a"]], ["name"], align="c")
    with pytest.raises(ValueError, match="cells"):
        markdown_table([["a", "b"]], ["name"])


def test_machine_line_without_baseline() -> None:
    line = machine_line(baseline_s=None)
    assert f"Python {platform.python_version()}" in line and f"numpy {np.__version__}" in line
    assert "cores" in line and "load average" in line and "Pendulum" not in line


def test_timed_blocks_counts_steps_and_episode_ends() -> None:
    run = timed_blocks(lambda: 2, block=8, seconds=0.0)
    assert (run.steps, run.episodes_ended) == (8, 2)


def test_shared_options() -> None:
    parser = script_parser("First line.\n\nMore.")
    add_out_argument(parser, "runs/x")
    add_seed_argument(parser, 7)
    add_roads_arguments(parser)
    assert parser.description == "First line."
    args = parser.parse_args([])
    assert (args.out, args.seed, args.roads, args.road_seed) == (Path("runs/x"), 7, 20, 5000)
    assert parser.parse_args(["--out", "o", "--seed", "3"]).out == Path("o")
