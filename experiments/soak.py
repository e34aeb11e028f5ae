"""Soak: a million random-action steps of ``gym.make("HCSDriving-v0")``, no NaN, no memory growth.

Run: ``python experiments/soak.py [--steps 1000000] [--seed 0]``. One env made by ``gym.make`` (its
wrappers included) steps with uniformly random actions, reset at every episode end (``reset(seed=S)``
once, then the seed's own sequence of roads); every observation and reward is checked finite, and the
process's resident set size (``VmRSS`` of ``/proc/self/status``) is sampled every 10,000 steps.
Printed: RSS at 100k steps and at the end and the growth between them (target <= 1 MB), the steps/s
of the loop (checks included) beside the machine line and its same-run Pendulum-v1 baseline.
``tests/test_soak.py`` runs the same :func:`soak` on 100k steps.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hcs_gym.reporting import ACTION_BLOCK, machine_line, random_actions, script_parser

SAMPLE_EVERY = 10_000
"""Steps between two RSS samples."""
MB = 1e6


def rss_bytes() -> int:
    """This process's resident set size, bytes (``VmRSS`` of ``/proc/self/status``)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise OSError("no VmRSS in /proc/self/status (Linux only)")


@dataclass(frozen=True)
class SoakResult:
    """A soak run: steps, episodes ended, steps whose observation or reward was not finite, the
    (step, RSS bytes) samples and the wall time of the loop (s)."""

    steps: int
    episodes: int
    non_finite_steps: int
    rss: tuple[tuple[int, int], ...]
    seconds: float

    def rss_at(self, step: int) -> int:
        """RSS (bytes) sampled at ``step`` (a multiple of the sampling period)."""
        return dict(self.rss)[step]

    def growth_bytes(self, start: int, end: int | None = None) -> int:
        """RSS growth (bytes) from step ``start`` to ``end`` (default: the last step)."""
        return self.rss_at(end if end is not None else self.steps) - self.rss_at(start)

    @property
    def steps_per_s(self) -> float:
        return self.steps / self.seconds


def soak(n_steps: int, seed: int = 0, sample_every: int = SAMPLE_EVERY) -> SoakResult:
    """Step ``gym.make("HCSDriving-v0")`` ``n_steps`` times with uniform random actions (a fresh block
    of :data:`hcs_gym.reporting.ACTION_BLOCK` from ``seed`` at a time), resetting at every episode end;
    count non-finite observations/rewards and sample the RSS every ``sample_every`` steps."""
    import gymnasium as gym

    import hcs_gym

    if n_steps % sample_every:
        raise ValueError(f"n_steps must be a multiple of sample_every ({sample_every}), got {n_steps}")
    env = gym.make(hcs_gym.ENV_ID)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    episodes = non_finite = 0
    samples = []
    start = time.perf_counter()
    for block_start in range(0, n_steps, ACTION_BLOCK):
        actions = random_actions(env.action_space, (ACTION_BLOCK,), rng)
        for step in range(block_start + 1, min(block_start + ACTION_BLOCK, n_steps) + 1):
            obs, reward, terminated, truncated, _ = env.step(actions[step - block_start - 1])
            if not (np.isfinite(obs).all() and math.isfinite(reward)):
                non_finite += 1
            if terminated or truncated:
                episodes += 1
                env.reset()
            if step % sample_every == 0:
                samples.append((step, rss_bytes()))
    seconds = time.perf_counter() - start
    env.close()
    return SoakResult(n_steps, episodes, non_finite, tuple(samples), seconds)


def main(argv: list[str] | None = None) -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--steps", type=int, default=1_000_000, help="steps (default 1,000,000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the actions and roads (default 0)")
    args = parser.parse_args(argv)
    print(machine_line())
    result = soak(args.steps, args.seed)
    first = min(100_000, args.steps)
    print(f"{result.steps:,} steps, {result.episodes:,} episodes, {result.non_finite_steps} non-finite steps")
    print(
        f"RSS at {first:,} steps: {result.rss_at(first) / MB:.1f} MB; at {result.steps:,}: "
        f"{result.rss_at(result.steps) / MB:.1f} MB; growth {result.growth_bytes(first) / MB:+.2f} MB "
        "(target <= 1 MB)"
    )
    print(f"{result.steps_per_s:,.0f} steps/s (gym.make env, random actions, finiteness checks included)")
    return 0 if result.non_finite_steps == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
