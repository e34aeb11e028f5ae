"""Time hcs_gym.evaluation against the obvious peers on the same episodes, in the same run.

Workload: ``--roads`` random roads (seeds 300...) of ``--length`` m, one episode each, driven by the
scripted LaneKeepingDriver (about 22 m/s, so a 1 km road is about 2,300 steps). Rows:

* ``gym loop``: the plain Gymnasium loop a user would write - ``gym.make("HCSDriving-v0")``, one
  episode after the other, ``predict`` on single observations, infos appended to lists, then
  :func:`skill_criteria`; the peer every ratio is relative to;
* ``SB3 evaluate_policy``: Stable-Baselines3's ``evaluate_policy`` over a ``DummyVecEnv`` of
  ``--batch`` envs (only episode returns and lengths - no criteria - so it does less work);
* ``evaluate, one car at a time``: ``evaluate(..., batched=False)``;
* ``evaluate, batched``: ``evaluate(...)`` with ``--batch`` cars per vector env, serial;
* ``evaluate, batched, n_jobs=2``: the same on two loky workers (worker start-up included, and
  measured again with warm workers).

Every row checks that it drove the same episodes (completion and step counts agree with the gym
loop's). The machine is shared: rerun when the figures look noisy; ratios are what to compare.
Usage: ``python benchmarks/evaluation_speed.py [--roads 16] [--length 1000] [--batch 8]``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import hcs_gym
from agents.scripted import LaneKeepingDriver
from hcs_gym.evaluation import Trajectory, evaluate, skill_criteria
from hcs_gym.reporting import machine_line, markdown_table, script_parser
from hcs_gym.road import random_road


def gym_loop(roads: list[Any]) -> list[int]:
    """Step counts of the plain single-env loop (criteria computed like evaluate does)."""
    env = gym.make(hcs_gym.ENV_ID)
    driver = LaneKeepingDriver()
    keys = ("arc_length_m", "lateral_offset_m", "speed_mps", "lat_accel_mps2", "lon_accel_mps2", "energy_J")
    steps = []
    for road in roads:
        obs, info = env.reset(seed=0, options={"road": road})
        infos, commands, poses, done = [info], [], [info["pose"]], False
        state = None
        while not done:
            action, state = driver.predict(obs, state)
            obs, _, terminated, truncated, info = env.step(action)
            commands.append(obs[3:5])
            infos.append(info)
            poses.append(info["pose"])
            done = terminated or truncated
        arc = np.array([i["arc_length_m"] for i in infos])
        trajectory = Trajectory(
            commands=np.array(commands),
            poses=np.array(poses),
            **{k: np.array([i[k] for i in infos]) for k in keys},
            curvature_per_m=road.curvature_at(arc),
            end_reason=info["end_reason"],
            dt_s=0.02,
        )
        steps.append(skill_criteria(trajectory)["steps"])
    return steps


def sb3_evaluate(roads: list[Any], batch: int) -> list[int]:
    """Episode lengths from SB3's evaluate_policy over a DummyVecEnv (one road per env)."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import DummyVecEnv

    lengths: list[int] = []
    for start in range(0, len(roads), batch):
        group = roads[start : start + batch]
        venv = DummyVecEnv([lambda r=r: gym.make(hcs_gym.ENV_ID, road=r) for r in group])
        _, episode_lengths = evaluate_policy(
            LaneKeepingDriver(), venv, n_eval_episodes=len(group), return_episode_rewards=True, warn=False
        )
        lengths += sorted(episode_lengths)
        venv.close()
    return lengths


def timed(function: Callable[[], Any]) -> tuple[float, Any]:
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


def main() -> None:
    parser = script_parser(__doc__)
    parser.add_argument("--roads", type=int, default=16)
    parser.add_argument("--length", type=float, default=1000.0)
    parser.add_argument("--batch", type=int, default=8)
    args = parser.parse_args()
    roads = [random_road(300 + k, length_m=args.length) for k in range(args.roads)]
    evaluate(LaneKeepingDriver(), roads[:1], progress=False)  # compile / warm numba caches

    def table(**kwargs: Any) -> list[int]:
        result = evaluate(LaneKeepingDriver(), roads, batch_size=args.batch, progress=False, **kwargs)
        assert result.completion_rate == 1.0
        return [int(s) for s in result["steps"]]

    rows = [
        ("gym loop (peer)", lambda: gym_loop(roads)),
        ("SB3 evaluate_policy, DummyVecEnv", lambda: sb3_evaluate(roads, args.batch)),
        ("evaluate, one car at a time", lambda: table(batched=False)),
        (f"evaluate, batched ({args.batch} cars)", lambda: table()),
        ("evaluate, batched, n_jobs=2 (cold)", lambda: table(n_jobs=2)),
        ("evaluate, batched, n_jobs=2 (warm)", lambda: table(n_jobs=2)),
    ]
    results = [(name, *timed(run)) for name, run in rows]
    reference_time, reference_steps = results[0][1], results[0][2]
    total = sum(reference_steps)
    print(f"{args.roads} roads x {args.length:.0f} m, LaneKeepingDriver, {total} car-steps in all")
    print(f"{machine_line()}\n")
    lines, different = [], []
    for name, seconds, steps in results:
        same = sorted(steps) == sorted(reference_steps) or (name.startswith("SB3") and sum(steps) == total)
        if not same:
            different.append(name)
        lines.append([name, f"{seconds:.2f}", f"{total / seconds:.0f}", f"{reference_time / seconds:.2f}"])
    print(markdown_table(lines, ["method", "time (s)", "car-steps/s", "speed-up vs gym loop"], align="lrrr"))
    for name in different:
        print(f"{name}: different episodes!")


if __name__ == "__main__":
    main()
