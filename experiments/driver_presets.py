"""The scripted driver presets on generated 2 km roads: completion, speed, steering and force statistics.

Every preset of :mod:`agents.scripted` (and the plain :class:`~agents.scripted.LaneKeepingDriver`,
the peer) drives one episode on each of ``--roads`` seeded random 2 km roads (car i of the vector
env: reset seed ``--seed + i``; the roads of a single env reset with that seed). Printed:

1. per driver: its true delay / granularity / order / style, the share of roads completed
   (``end_reason == "road_end"``; target >= 95 %), mean speed, |steering| and force
   statistics, time on the brake, peak lateral acceleration;
2. two-sample Kolmogorov-Smirnov distances (scipy) between the pooled per-step speed, steering and
   force distributions of preset pairs — the matched pair (tom, tim) should be close on all three
   while other pairs are far apart;
3. the cost of ``predict`` per car-step, as a ratio to the lane-keeping peer in the same run.

Plots in ``--out``: distributions.png (the three distributions per preset) and traces.png (the
first 40 s of each preset's shipped test recording on road 200: the styles side by side).

    .venv/bin/python experiments/driver_presets.py [--roads 40] [--seed 1000] [--out runs/driver_presets]
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import ks_2samp

from agents.scripted import PRESETS, LaneKeepingDriver, preset
from hcs_gym.recording.shipped import shipped_dataset
from hcs_gym.reporting import add_out_argument, add_seed_argument, machine_line, script_parser
from hcs_gym.vector_env import HCSDrivingVectorEnv

PEER = "lane-keeper"
MPS_TO_MPH = 3600.0 / 1609.344


@dataclass
class Drive:
    """One driver's first episode on every road: per-step samples pooled over the cars."""

    completed: float
    speed_mps: np.ndarray
    steer_rad: np.ndarray
    force_n: np.ndarray
    lat_accel_mps2: np.ndarray
    predict_s: float
    car_steps: int


def drive(policy: object, n_roads: int, seed: int) -> Drive:
    """Drive ``n_roads`` cars, one episode each, collecting the live cars' samples."""
    env = HCSDrivingVectorEnv(n_roads)
    observation, _ = env.reset(seed=seed)
    state, live = None, np.ones(n_roads, dtype=bool)
    completed = np.zeros(n_roads, dtype=bool)
    columns: dict[str, list[np.ndarray]] = {"speed": [], "steer": [], "force": [], "lat": []}
    predict_s, car_steps = 0.0, 0
    while live.any():
        start = time.perf_counter()
        action, state = policy.predict(observation, state)
        predict_s += time.perf_counter() - start
        car_steps += n_roads
        observation, _, terminated, truncated, info = env.step(action)
        for key, values in (
            ("speed", info["speed_mps"]),
            ("steer", action[:, 0]),
            ("force", action[:, 1]),
            ("lat", info["lat_accel_mps2"]),
        ):
            columns[key].append(np.asarray(values)[live])
        ended = live & (terminated | truncated)
        if ended.any():
            completed[ended] = info["end_reason"][ended] == "road_end"
            live &= ~ended
    env.close()
    pooled = {key: np.concatenate(values) for key, values in columns.items()}
    return Drive(
        float(completed.mean()),
        pooled["speed"],
        pooled["steer"],
        pooled["force"],
        pooled["lat"],
        predict_s,
        car_steps,
    )


def plot(drives: dict[str, Drive], out: Path) -> Path:
    """Histograms of speed, steering and force per driver."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for name, result in drives.items():
        for ax, values, label in zip(
            axes,
            (result.speed_mps, result.steer_rad, result.force_n),
            ("speed (m/s)", "steering delta (rad)", "P_f (N)"),
            strict=True,
        ):
            ax.hist(values, bins=80, histtype="step", density=True, label=name)
            ax.set_xlabel(label)
    axes[0].set_ylabel("density")
    axes[2].legend()
    fig.suptitle("Scripted driver presets on generated 2 km roads (per-step distributions)")
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "distributions.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_traces(out: Path, seconds: float = 40.0) -> Path | None:
    """Steering and force of each preset's first shipped test episode (the same road for all):
    the styles side by side, like the source-data halves of the article's Fig. 5; None without the
    shipped recordings."""
    try:
        paths = {name: shipped_dataset(name, "test") for name in PRESETS}
    except FileNotFoundError:
        return None
    if not all(path.exists() for path in paths.values()):
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hcs_gym.recording import load

    fig, axes = plt.subplots(2, 1, figsize=(13, 6), sharex=True)
    for name, path in paths.items():
        episode = load(path, [0])[0]
        steps = min(episode.n_steps, round(seconds / episode.metadata.dt_s))
        time_s = np.arange(steps) * episode.metadata.dt_s
        axes[0].plot(time_s, episode.commands[:steps, 0], lw=0.9, label=name)
        axes[1].plot(time_s, episode.commands[:steps, 1], lw=0.9, label=name)
    axes[0].set_ylabel("steering delta (rad)")
    axes[1].set_ylabel("P_f (N)")
    axes[1].set_xlabel("time (s)")
    axes[0].legend(ncol=len(PRESETS))
    fig.suptitle(f"Shipped recordings: the first {seconds:.0f} s of each preset on road 200")
    fig.tight_layout()
    path = out / "traces.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main() -> None:
    parser = script_parser(__doc__)
    parser.add_argument("--roads", type=int, default=40)
    add_seed_argument(parser, 1000, help="reset seed of the first road's car")
    add_out_argument(parser, "runs/driver_presets")
    args = parser.parse_args()
    drives = {PEER: drive(LaneKeepingDriver(), args.roads, args.seed)}
    drives.update({name: drive(preset(name), args.roads, args.seed) for name in PRESETS})

    print(f"{args.roads} generated 2 km roads (reset seeds {args.seed}..{args.seed + args.roads - 1})\n")
    print(
        f"{'driver':<12} {'delay':>5} {'tau':>3} {'order':>5} {'style':<10} {'done %':>6} {'speed m/s':>9} "
        f"{'(mph)':>5} {'|delta| mean':>12} {'delta sd':>8} {'P_f mean':>8} {'P_f sd':>6} {'brake %':>7} "
        f"{'max |a_y|':>9}"
    )
    for name, result in drives.items():
        params = PRESETS.get(name)
        spec = (
            ("-", "-", "-", "plain")
            if params is None
            else (params.delay_steps, params.tau_steps, params.order, "smooth" if params.smooth else "abrupt")
        )
        print(
            f"{name:<12} {spec[0]:>5} {spec[1]:>3} {spec[2]:>5} {spec[3]:<10} {100 * result.completed:>6.1f} "
            f"{result.speed_mps.mean():>9.2f} {result.speed_mps.mean() * MPS_TO_MPH:>5.1f} "
            f"{np.abs(result.steer_rad).mean():>12.4f} {result.steer_rad.std():>8.4f} "
            f"{result.force_n.mean():>8.0f} {result.force_n.std():>6.0f} "
            f"{100 * np.mean(result.force_n < 0):>7.1f} {np.abs(result.lat_accel_mps2).max():>9.2f}"
        )

    print("\nKolmogorov-Smirnov distance of the per-step distributions (0 = identical, 1 = disjoint)")
    print(f"{'pair':<16} {'speed':>6} {'steering':>8} {'force':>6}")
    for a, b in itertools.combinations(PRESETS, 2):
        d = [
            ks_2samp(getattr(drives[a], key), getattr(drives[b], key)).statistic
            for key in ("speed_mps", "steer_rad", "force_n")
        ]
        print(f"{a + ' / ' + b:<16} {d[0]:>6.3f} {d[1]:>8.3f} {d[2]:>6.3f}")

    peer = drives[PEER].predict_s / drives[PEER].car_steps
    print(f"\n{machine_line()}")
    print(f"predict cost per car-step (batches of {args.roads} cars); peer {PEER}: {1e6 * peer:.2f} us")
    for name in PRESETS:
        cost = drives[name].predict_s / drives[name].car_steps
        print(f"{name:<12} {1e6 * cost:6.2f} us  x{cost / peer:.2f} of the peer")
    print(f"\nplots: {plot(drives, args.out)}, {plot_traces(args.out) or '(no recordings)'}")


if __name__ == "__main__":
    main()
