"""PPO and SAC on HCSDriving-v0: completion of unseen 2 km roads within 10 minutes of wall time on 2 cores.

Each algorithm in turn (never two at once) is trained by :func:`agents.rl.train_rl` with its tuned
defaults (:data:`agents.rl.DEFAULTS`) for ``--timesteps-<algo>`` samples, checking the held-out roads
(``--roads`` generated 2 km roads, ``random_road(900_000 + i)``, never used in training) every
``--checks``-th of the budget. The final policy is then loaded back from disk
(:func:`agents.rl.load_rl_policy`) and scored by :func:`hcs_gym.evaluation.evaluate` on the same roads
at 50 Hz, beside the peer measured in the same run: the scripted
:class:`~agents.scripted.LaneKeepingDriver` on the same roads. Targets: >= 90 % of the
roads completed, total wall time (setup, training, checks, saving) <= 600 s.

Printed: the summary table (samples, wall times, completion, average speed, RMS offset, peak lateral
acceleration, end reasons, the first check at >= 90 %, the 1-minute load average before and after);
the curve (every check: samples, training wall time, completion, speed); the throughput of the
vector-env adapter against SB3's DummyVecEnv over ``gym.make`` envs (samples/s, ratio, same run).
Written to ``--out``: ``summary.md``, ``curve.csv``, ``rl_baselines.png`` (completion and speed against
training wall time and samples) and each algorithm's policy directory.

    .venv/bin/python experiments/rl_baselines.py [--algos ppo sac] [--roads 20] [--seed 0]
                                                [--out runs/experiments/rl_baselines]
"""

from __future__ import annotations

import csv
import os
from dataclasses import asdict

import numpy as np

from agents.rl import DEFAULTS, EvalPoint, held_out_roads, load_rl_policy, plot_curves, train_rl
from agents.rl.vec_env import HCSVecEnv, make_reference_vec_env
from agents.scripted import LaneKeepingDriver
from hcs_gym.evaluation import EvaluationTable, evaluate
from hcs_gym.reporting import (
    add_out_argument,
    add_seed_argument,
    machine_line,
    markdown_table,
    script_parser,
    timed_blocks,
)

TARGET_COMPLETION = 0.9
BUDGET_S = 600.0
DEFAULT_TIMESTEPS = {"ppo": 1_200_000, "sac": 300_000, "td3": 300_000}
PEER = "lane-keeper"
SUMMARY_COLUMNS = (
    "policy",
    "samples",
    "train wall (s)",
    "total wall (s)",
    "completed",
    "avg speed (m/s)",
    "RMS offset (m)",
    "max lat. acc. (m/s^2)",
    "ends",
    "first >= 90 % (train s / samples)",
    "load 1-min (before/after)",
)


def adapter_throughput(n_envs: int, action_repeat: int, seconds: float) -> dict[str, float]:
    """Samples/s of HCSVecEnv and of DummyVecEnv over gym.make envs, fixed mid-range actions."""
    rates = {}
    for name, make in (("HCSVecEnv", HCSVecEnv), ("DummyVecEnv", make_reference_vec_env)):
        env = make(n_envs, action_repeat=action_repeat)
        env.seed(0)
        env.reset()
        actions = np.tile(np.array([0.0, 0.4], dtype=np.float32), (n_envs, 1))

        def step(env: object = env, actions: np.ndarray = actions) -> int:
            env.step(actions)
            return 0  # fixed actions: episode ends are not counted

        run = timed_blocks(step, 1, seconds)
        rates[name] = run.steps_per_s * n_envs
        env.close()
    return rates


def first_at_target(curve: list[EvalPoint]) -> str:
    for point in curve:
        if point.completion_rate >= TARGET_COMPLETION:
            return f"{point.train_wall_s:.0f} s / {point.samples / 1e3:.0f}k"
    return "never"


def main() -> None:
    parser = script_parser(__doc__)
    parser.add_argument("--algos", nargs="+", default=["ppo", "sac"], choices=sorted(DEFAULTS))
    for algo, steps in DEFAULT_TIMESTEPS.items():
        parser.add_argument(f"--timesteps-{algo}", type=int, default=steps, help=f"{algo} budget (samples)")
    add_seed_argument(parser, help="training seed")
    parser.add_argument("--roads", type=int, default=20, help="held-out 2 km roads checked during training")
    parser.add_argument(
        "--test-roads", type=int, default=50, help="held-out 2 km roads of the final evaluation"
    )
    parser.add_argument("--checks", type=int, default=20, help="held-out checks per run")
    add_out_argument(parser, "runs/experiments/rl_baselines")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    roads, test_roads = held_out_roads(args.roads), held_out_roads(args.test_roads)
    print(
        f"{machine_line()}\nheld-out 2 km roads random_road(900000 + i): {args.roads} checked during "
        f"training, {args.test_roads} in the final evaluation"
    )
    peer = evaluate(LaneKeepingDriver(), test_roads, n_jobs=1, progress=False)
    rows, curves = [], {}
    for algo in args.algos:
        timesteps = getattr(args, f"timesteps_{algo}")
        print(f"\n{algo.upper()} settings: {DEFAULTS[algo].to_dict()}; {timesteps} samples")
        load_before = os.getloadavg()[0]
        result = train_rl(
            algo, timesteps, args.seed, args.out / algo, eval_roads=roads,
            eval_every=max(timesteps // args.checks, 1), overwrite=True,
        )  # fmt: skip
        load_after = os.getloadavg()[0]
        policy = load_rl_policy(args.out / algo)
        table = evaluate(policy, test_roads, n_jobs=1, progress=False)
        curves[algo.upper()] = result.curve
        rows.append((algo.upper(), result, table, (load_before, load_after)))

    lines = []
    for name, result, table, (before, after) in rows:
        first, load = first_at_target(result.curve), f"{before:.1f} / {after:.1f}"
        lines.append(_row(name, table, result.samples, result.train_wall_s, result.wall_s, first, load))
    lines.append(_row(PEER, peer, None, None, None, "-", "-"))
    summary_md = markdown_table(lines, SUMMARY_COLUMNS)
    print("\n" + summary_md)
    for name, result, table, _ in rows:
        ok = table.completion_rate >= TARGET_COMPLETION and result.wall_s <= BUDGET_S
        verdict = "met" if ok else "NOT met"
        print(f"{name}: target (>= {TARGET_COMPLETION:.0%} within {BUDGET_S:.0f} s) {verdict}")

    print("\ncurve: held-out completion and average speed at each check")
    print(f"{'algo':<5} {'samples':>9} {'train s':>8} {'completed':>9} {'speed':>6}")
    with (args.out / "curve.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["algo", *asdict(next(iter(curves.values()))[0]).keys()])
        for name, curve in curves.items():
            for p in curve:
                writer.writerow([name, *asdict(p).values()])
                rate, speed = p.completion_rate, p.average_speed_mps
                print(f"{name:<5} {p.samples:>9} {p.train_wall_s:>8.0f} {rate:>9.0%} {speed:>6.1f}")
    plot_curves(curves, args.out / "rl_baselines.png", target=TARGET_COMPLETION)

    settings = DEFAULTS[args.algos[0]]
    rates = adapter_throughput(settings.n_envs, settings.action_repeat, seconds=3.0)
    n, repeat = settings.n_envs, settings.action_repeat
    print(f"\nadapter throughput, {n} cars, action repeat {repeat}, fixed actions:")
    for name, rate in rates.items():
        print(f"{name:<12} {rate:10.0f} samples/s  x{rate / rates['DummyVecEnv']:.2f} of DummyVecEnv")
    (args.out / "summary.md").write_text(summary_md + "\n")
    print(f"\nwritten: {args.out / 'summary.md'}, {args.out / 'curve.csv'}, {args.out / 'rl_baselines.png'}")


def _row(
    name: str,
    table: EvaluationTable,
    samples: int | None,
    train_s: float | None,
    wall_s: float | None,
    first: str,
    load: str,
) -> list[str]:
    """One summary row's cells; None (the scripted peer, which is not trained) prints as "-"."""
    ends = ", ".join(f"{k} {v}" for k, v in sorted(table.end_reasons().items()))
    speed = table.statistic("average_speed_mps", "mean")
    offset, lat = table.statistic("rms_offset_m", "mean"), table.statistic("max_abs_lat_accel_mps2", "max")
    rate = f"{table.completion_rate:.0%}"
    times = [_text(samples, "d"), _text(train_s, ".0f"), _text(wall_s, ".0f")]
    return [name, *times, rate, f"{speed:.1f}", f"{offset:.2f}", f"{lat:.1f}", ends, first, load]


def _text(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


if __name__ == "__main__":
    main()
