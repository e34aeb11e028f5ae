"""Throughput of HCSDriving-v0 against Gymnasium's Pendulum-v1 and highway-env's racetrack-v1.

One run measures, with uniformly random actions (drawn in advance, in blocks, so sampling is not
timed), episode ends and resets inside the timed loop and rendering off:

* HCSDriving-v0 as a single env through ``gym.make`` (with Gymnasium's default wrappers),
* the natively batched vector env through ``gym.make_vec(..., vectorization_mode="vector_entry_point")``
  at N = 1, 64, 1024, 4096 (rewards, terminations and infos included, Next-step autoreset),
* Pendulum-v1 and racetrack-v1 through ``gym.make``.

Each configuration runs ``--repeats`` times for at least ``--seconds``; the best run counts (the
machine is shared). Targets: single-env steps/s >= Pendulum-v1's in the same run, and
>= 5,000,000 car-steps/s at N = 4096.

    .venv/bin/python benchmarks/env_throughput.py [--seconds 2] [--repeats 3]
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

import hcs_gym
from hcs_gym.reporting import (
    ACTION_BLOCK,
    BASELINE_ENV_ID,
    StepRun,
    machine_line,
    markdown_table,
    random_actions,
    script_parser,
    time_env_steps,
    timed_blocks,
)

VECTOR_SIZES = (1, 64, 1024, 4096)
VECTOR_TARGET_CAR_STEPS = 5_000_000


@dataclass
class Measurement:
    name: str
    n_cars: int
    run: StepRun

    @property
    def steps_per_s(self) -> float:
        return self.run.steps_per_s

    @property
    def car_steps_per_s(self) -> float:
        return self.steps_per_s * self.n_cars


def time_single(make: Callable[[], gym.Env], name: str, seconds: float) -> Measurement:
    """Step one env for ``seconds``, resetting at every episode end."""
    return Measurement(name, 1, time_env_steps(make, seconds))


def time_vector(n_cars: int, seconds: float) -> Measurement:
    """Step the native vector env for ``seconds`` (autoresets inside)."""
    env = gym.make_vec(hcs_gym.ENV_ID, num_envs=n_cars, vectorization_mode="vector_entry_point")
    block = max(4, ACTION_BLOCK // max(1, n_cars // 64))
    actions = random_actions(env.single_action_space, (block, n_cars), np.random.default_rng(0))
    env.reset(seed=0)
    for k in range(10):
        env.step(actions[k % block])
    env.reset(seed=1)

    def step_block() -> int:
        ended = 0
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            ended += int(np.count_nonzero(terminated | truncated))
        return ended

    run = timed_blocks(step_block, block, seconds)
    env.close()
    return Measurement(f"HCSDriving-v0 vector (N={n_cars})", n_cars, run)


def best_of(repeats: int, run: Callable[[], Measurement]) -> Measurement:
    return max((run() for _ in range(repeats)), key=lambda m: m.steps_per_s)


def main() -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--seconds", type=float, default=2.0, help="minimum timed seconds per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per configuration (best counts)")
    args = parser.parse_args()

    import highway_env  # noqa: F401  (registers racetrack-v1)

    gym.logger.min_level = gym.logger.ERROR
    results = [
        best_of(
            args.repeats,
            lambda: time_single(lambda: gym.make(hcs_gym.ENV_ID), "HCSDriving-v0 (gym.make)", args.seconds),
        ),
        *(best_of(args.repeats, lambda n=n: time_vector(n, args.seconds)) for n in VECTOR_SIZES),
        best_of(
            args.repeats,
            lambda: time_single(
                lambda: gym.make(BASELINE_ENV_ID), f"{BASELINE_ENV_ID} (gym.make)", args.seconds
            ),
        ),
        best_of(
            1,
            lambda: time_single(
                lambda: gym.make("racetrack-v1"), "racetrack-v1 (gym.make)", max(args.seconds, 3.0)
            ),
        ),
    ]
    pendulum = next(m for m in results if m.name.startswith(BASELINE_ENV_ID))
    single = results[0]
    print(
        f"\nenv_throughput: best of {args.repeats} x >= {args.seconds:g} s, random actions, resets in the "
        f"loop; the same-run baseline is the Pendulum-v1 row\n{machine_line(baseline_s=None)}\n"
    )
    columns = [
        "environment",
        "cars",
        "steps/s",
        "car-steps/s",
        "car-steps/s vs Pendulum-v1",
        "episodes ended",
    ]
    rows = [
        [
            m.name,
            m.n_cars,
            f"{m.steps_per_s:,.0f}",
            f"{m.car_steps_per_s:,.0f}",
            f"{m.car_steps_per_s / pendulum.car_steps_per_s:,.2f}",
            f"{m.run.episodes_ended:,}",
        ]
        for m in results
    ]
    print(markdown_table(rows, columns, align="lrrrrr"))
    big = next(m for m in results if m.n_cars == max(VECTOR_SIZES))
    print(
        f"\nsingle env / Pendulum-v1 steps/s: {single.steps_per_s / pendulum.steps_per_s:.2f} (target >= 1)"
    )
    print(
        f"vector N={big.n_cars}: {big.car_steps_per_s / 1e6:.2f} M car-steps/s "
        f"= {big.car_steps_per_s / VECTOR_TARGET_CAR_STEPS:.2f} x the 5 M target"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
