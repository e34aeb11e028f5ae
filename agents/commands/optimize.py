"""``hcs-gym optimize``: SPSA over a stable HCS model's weights for a skill criterion (agents.skill)."""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path
from typing import Any

from agents.commands._options import (
    ROAD_LENGTH,
    ROADS,
    SEED,
    add_quiet_argument,
    add_ray_address_argument,
    add_seed_argument,
    int_in,
)
from agents.commands._outputs import check_writable_file

HELP = "optimise a stable HCS model's weights for a skill criterion by SPSA; progress bar"
MAX_ITERATIONS = 10_000
"""Bound of --iterations (each drives 2 q models on every training road)."""
SCOPE_NAMES = ("all", "output")
"""The weight scopes (agents.skill.optimise.SCOPES)."""
SKILL_NAMES = ("energy", "lane")
"""The built-in skill criteria (agents.skill.index.SKILL_INDICES)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", type=Path, metavar="MODEL", help="a stable HCS model file (hcs-gym train)")
    parser.add_argument(
        "--criterion",
        default="energy",
        metavar="NAME",
        help=f"the skill index J to lower: {', '.join(SKILL_NAMES)} (docs/skill-optimisation.md)",
    )
    parser.add_argument(
        "--out", type=Path, required=True, metavar="MODEL2", help="optimised model file to write"
    )
    parser.add_argument(
        "--iterations", type=int_in(1, MAX_ITERATIONS), default=120, metavar="N", help="SPSA iterations"
    )
    parser.add_argument(
        "--fixed-roads",
        action="store_true",
        help="drive the same training roads in every iteration (default: fresh roads per iteration)",
    )
    parser.add_argument(
        "--scope",
        choices=SCOPE_NAMES,
        default="output",
        help="the weights searched: all, or the output layer's",
    )
    parser.add_argument(
        "--training-roads", type=ROADS, default=20, metavar="N", help="random roads J is measured on"
    )
    parser.add_argument(
        "--training-road-seed", type=SEED, default=6000, metavar="S", help="the first training road's seed"
    )
    parser.add_argument(
        "--training-road-length",
        type=ROAD_LENGTH,
        default=1000.0,
        metavar="M",
        help="training road length, m",
    )
    add_ray_address_argument(parser, "every model driven in this process, in one vector env")
    add_seed_argument(parser, "seed of SPSA's perturbations")
    add_quiet_argument(parser, "progress bar")


def file_sha256(path: Path) -> str:
    """The SHA-256 of the file's bytes, hex."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _optimise(args: argparse.Namespace, agent: Any, index: Any) -> tuple[Any, list[list[str]]]:
    """Gate, optimise, judge on the unseen roads; the model and the before/after table rows."""
    from tqdm.auto import tqdm

    from agents.skill.gate import check_stable, completion, unseen_roads
    from agents.skill.optimise import mean_speed, optimise_skill, training_roads
    from agents.skill.rollouts import drive_models, episodes_on

    use_ray = args.ray_address is not None
    before = check_stable(agent, str(args.model), use_ray=use_ray)
    origin = {"source_file": args.model.name, "source_sha256": file_sha256(args.model)}
    with tqdm(total=args.iterations, desc="SPSA", unit="it", disable=args.quiet) as bar:

        def on_iteration(k: int, result: Any) -> None:
            bar.update(1)
            value = result.iterate_value(k)
            bar.set_postfix(y=f"{value:.4g}" if value is not None else "-")

        result = optimise_skill(
            agent,
            index,
            iterations=args.iterations,
            seed=args.seed,
            scope=args.scope,
            roads=training_roads(args.training_roads, args.training_road_seed, args.training_road_length),
            fresh_roads=not args.fixed_roads,
            use_ray=use_ray,
            origin=origin,
            on_iteration=on_iteration,
        )
    after = drive_models([result.model], episodes_on(unseen_roads()), use_ray=use_ray)[0] or []
    summary = result.model.training_["optimisation"]
    summary["unseen_J_before"], summary["unseen_J_after"] = index(before), index(after)
    rows = [
        [
            "training roads",
            f"{result.before.J:.4g}",
            f"{result.after.J:.4g}",
            f"{result.before.speed_mps:.2f}",
            f"{result.after.speed_mps:.2f}",
            f"{result.before.completion:.0%}",
            f"{result.after.completion:.0%}",
        ],
        [
            f"{len(before)} unseen roads",
            f"{index(before):.4g}",
            f"{index(after):.4g}",
            f"{mean_speed(before):.2f}",
            f"{mean_speed(after):.2f}",
            f"{completion(before):.0%}",
            f"{completion(after):.0%}",
        ],
    ]
    return result.model, rows


def run(args: argparse.Namespace) -> int:
    from contextlib import nullcontext

    from agents.imitation.hcs import HCSAgent
    from agents.skill.index import skill_index
    from hcs_gym.reporting import markdown_table

    check_writable_file(args.out, "--out")
    if args.out.resolve() == args.model.resolve():
        raise ValueError(f"--out {args.out}: is the source model itself; write the optimised model elsewhere")
    index = skill_index(args.criterion)
    agent = HCSAgent.load(args.model)
    if args.ray_address is None:
        session: Any = nullcontext()
    else:
        from hcs_gym.distributed import ray_session

        session = ray_session(args.ray_address)
    with session:
        model, rows = _optimise(args, agent, index)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    model.save(args.out)
    print(f"{index.name} index J ({index.unit}; lower is better), mean speed (m/s), completion:")
    names = ["roads", "J before", "J after", "speed before", "speed after", "completed before", "after"]
    print(markdown_table(rows, names))
    print(f"→ {args.out}")
    return 0
