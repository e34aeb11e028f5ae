"""The article's skill criteria and Fig. 9 stability profiles for the five scripted driver presets.

Protocol: each preset of :mod:`agents.scripted` (stan, oliver, nora, tom, tim) drives the three
unseen 2 km test roads of the shipped recordings (random roads 200-202, start 20 m/s) with motor-noise
seeds 0-4 - five runs of each driver on each road, the "repeated runs" of long-term consistency
(``cv_seeds`` over the noise seeds). Printed: the mean of the main criteria per driver, the
consistency of three of them, and each driver's s-curve success map (radii 10-160 m, start speeds
10-40 m/s, noise seed 0), saved as PNG heatmaps with the criteria CSV under ``--out``.

The article's qualitative claims to compare (Future Work): Stan's strategy gives "a smoother ride"
and is "significantly more fuel-efficient"; Oliver "achieves higher average speeds" (72 vs 56 mph)
and "exhibits stability for a broader range of initial and environmental conditions (Fig. 9)". The
presets are synthetic stand-ins for those people, so whether they agree is a finding, not a target.

Usage: ``python experiments/skill_criteria.py [--jobs 2] [--out runs/skill_criteria]``.
"""

from __future__ import annotations

import time

import numpy as np

from agents.scripted import PRESETS, preset
from hcs_gym.evaluation import EvaluationTable, evaluate, stability_profile
from hcs_gym.reporting import add_out_argument, machine_line, markdown_table, script_parser
from hcs_gym.road import random_road

TEST_ROADS = (200, 201, 202)
NOISE_SEEDS = (0, 1, 2, 3, 4)
RADII_M = (10.0, 20.0, 40.0, 80.0, 160.0)
SPEEDS_MPS = (10.0, 20.0, 30.0, 40.0)
SHOWN = (
    ("completion", "completed"),
    ("avg speed (m/s)", "average_speed_mps"),
    ("energy (kJ/km)", "energy_kJ_per_km"),
    ("RMS offset (m)", "rms_offset_m"),
    ("max |a_lat| (m/s²)", "max_abs_lat_accel_mps2"),
    ("max |a_lon| (m/s²)", "max_abs_lon_accel_mps2"),
    ("tight-turn speed (m/s)", "tight_mean_speed_mps"),
    ("RMS steer (rad)", "rms_steer_rad"),
    ("RMS steer rate (rad/s)", "rms_steer_rate_radps"),
    ("RMS force rate (N/s)", "rms_force_rate_Nps"),
    ("steer jumps", "steer_jumps"),
    ("force jumps", "force_jumps"),
)
CONSISTENCY = ("average_speed_mps", "energy_kJ_per_km", "rms_offset_m")


def driver_table(name: str, roads: list, jobs: int) -> EvaluationTable:
    """All runs of one preset: every noise seed on every road, the noise seed in the seed column."""
    runs = [evaluate(preset(name, seed=s), roads, n_jobs=jobs, progress=False) for s in NOISE_SEEDS]
    seeds = np.repeat(NOISE_SEEDS, len(roads))
    return EvaluationTable.concat(runs, seed=seeds, episode=np.arange(len(seeds)))


def main() -> None:
    parser = script_parser(__doc__)
    parser.add_argument("--jobs", type=int, default=2)
    add_out_argument(parser, "runs/skill_criteria")
    args = parser.parse_args()
    roads = [random_road(seed) for seed in TEST_ROADS]
    start = time.perf_counter()
    tables = {name: driver_table(name, roads, args.jobs) for name in PRESETS}
    criteria_s = time.perf_counter() - start
    args.out.mkdir(parents=True, exist_ok=True)

    print(
        f"Skill criteria: {len(PRESETS)} presets x {len(TEST_ROADS)} roads x {len(NOISE_SEEDS)} noise seeds "
        f"(means over the {len(TEST_ROADS) * len(NOISE_SEEDS)} runs of each driver)\n"
    )
    rows = []
    for name, table in tables.items():
        table.to_csv(args.out / f"{name}_criteria.csv")
        rows.append([name, *(f"{table.statistic(column, 'mean'):.4g}" for _, column in SHOWN)])
    align = "l" + "r" * len(SHOWN)
    print(markdown_table(rows, ["driver", *(label for label, _ in SHOWN)], align))
    print("\nLong-term consistency: cv_seeds (std / mean over the 5 noise seeds, averaged over roads)\n")
    rows = [[name, *(f"{t.statistic(c, 'cv_seeds'):.3g}" for c in CONSISTENCY)] for name, t in tables.items()]
    print(markdown_table(rows, ["driver", *CONSISTENCY], "l" + "r" * len(CONSISTENCY)))

    start = time.perf_counter()
    for name in PRESETS:
        profile = stability_profile(
            preset(name),
            RADII_M,
            SPEEDS_MPS,
            n_jobs=args.jobs,
            progress=False,
            png_path=args.out / f"{name}_stability.png",
            title=f"stability profile: {name}",
        )
        done = f"{profile.success.sum()} of {profile.success.size} cells completed"
        print(f"\nStability profile of {name}: {done}\n")
        print(profile.to_markdown())
    stability_s = time.perf_counter() - start
    print(
        f"\ncriteria runs {criteria_s:.1f} s, stability profiles {stability_s:.1f} s (n_jobs={args.jobs}); "
        f"files in {args.out}/\n{machine_line()}"
    )


if __name__ == "__main__":
    main()
