"""``hcs-gym demo``: the scripted lane-keeping driver on a generated road, as a picture."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

HELP = "drive the scripted lane-keeping controller over a generated road (headless) and plot the run"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=0, help="reset seed: picks the random road (default 0)")
    parser.add_argument(
        "--road",
        default="random",
        help="'random' (a seeded 2 km road), 's-curve', or a highway-env env id such as racetrack-v1",
    )
    parser.add_argument("--cruise-speed", type=float, default=22.0, help="the driver's cruise speed, m/s")
    parser.add_argument("--out", type=Path, default=Path("runs/demo"), help="output directory (runs/demo)")


def drive(road: Any, seed: int, cruise_speed_mps: float) -> dict[str, Any]:
    """One episode of LaneKeepingDriver; the traces the plot needs and the episode's metadata."""
    import gymnasium as gym
    import numpy as np

    import hcs_gym
    from agents.scripted import LaneKeepingDriver

    env = gym.make(hcs_gym.ENV_ID, road=road)
    driver = LaneKeepingDriver(cruise_speed_mps=cruise_speed_mps)
    obs, info = env.reset(seed=seed)
    poses, speeds, offsets, commands, infos = [info["pose"]], [info["speed_mps"]], [0.0], [], []
    while True:
        action, _ = driver.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        commands.append(action)
        poses.append(info["pose"])
        speeds.append(info["speed_mps"])
        offsets.append(info["lateral_offset_m"])
        infos.append(info)
        if terminated or truncated:
            break
    result = {
        "road": env.unwrapped.road,
        "metadata": env.unwrapped.episode_metadata,
        "poses": np.array(poses),
        "speeds": np.array(speeds),
        "offsets": np.array(offsets),
        "commands": np.array(commands),
        "final": info,
        "max_lat_accel": max(abs(i["lat_accel_mps2"]) for i in infos),
    }
    env.close()
    return result


def plot(run: dict[str, Any], path: Path) -> None:
    """Top-down road with the driven path coloured by speed, and speed / steering / force traces."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import LineCollection

    from hcs_gym.env import DT_S

    road = run["road"]
    s = np.linspace(0.0, road.length_m, max(200, int(road.length_m)))
    median = road.point_at(s)
    heading = road.heading_at(s)
    normal = np.column_stack([-np.sin(heading), np.cos(heading)]) * (0.5 * road.width_m)
    fig = plt.figure(figsize=(14, 7), layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=(1.3, 1.0))
    top = fig.add_subplot(grid[:, 0])
    for side in (normal, -normal):
        top.plot(*(median + side).T, color="0.35", lw=0.8)
    top.plot(*median.T, color="0.6", lw=0.6, ls="--", label="median")
    xy = run["poses"][:, :2]
    segments = np.stack([xy[:-1], xy[1:]], axis=1)
    path_line = LineCollection(segments, array=run["speeds"][1:], cmap="viridis", lw=2.0)
    top.add_collection(path_line)
    fig.colorbar(path_line, ax=top, label="speed (m/s)", shrink=0.7)
    top.plot(*xy[0], "go", label="start")
    top.plot(*xy[-1], "rs", label=f"end: {run['final']['end_reason']}")
    top.set_aspect("equal")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title(f"{road!r}")
    top.legend(loc="best", fontsize=8)
    t = np.arange(len(run["speeds"])) * DT_S
    traces = (
        (t, run["speeds"], "speed (m/s)"),
        (t[1:], run["commands"][:, 0], "steering delta (rad)"),
        (t[1:], run["commands"][:, 1] / 1000.0, "force P_f (kN)"),
    )
    for row, (x, y, label) in enumerate(traces):
        ax = fig.add_subplot(grid[row, 1])
        ax.plot(x, y, lw=0.8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if row == 2:
            ax.set_xlabel("time (s)")
    fig.suptitle("hcs-gym demo: LaneKeepingDriver on HCSDriving-v0")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from hcs_gym.env import DT_S

    road: Any = {"generator": "s_curve", "radius_m": 60.0} if args.road == "s-curve" else args.road
    result = drive(road, args.seed, args.cruise_speed)
    out: Path = args.out
    picture = out / "demo.png"
    plot(result, picture)
    metadata_path = out / "episode.json"
    metadata_path.write_text(json.dumps(result["metadata"], indent=1))
    final = result["final"]
    steps = len(result["commands"])
    print(f"road: {result['road']!r} (reset seed {args.seed})")
    print(f"episode: {final['end_reason']} after {steps} steps = {steps * DT_S:.1f} s, "
          f"{final['arc_length_m']:.0f} of {final['road_length_m']:.0f} m")  # fmt: skip
    print(f"speed: mean {np.mean(result['speeds']):.1f} m/s, max {np.max(result['speeds']):.1f} m/s; "
          f"max |lateral offset| {np.max(np.abs(result['offsets'])):.2f} m; max |lateral acceleration| "
          f"{result['max_lat_accel']:.2f} m/s^2; energy {final['energy_J'] / 1e6:.2f} MJ")  # fmt: skip
    print(f"saved {picture} and {metadata_path}")
    return 0
