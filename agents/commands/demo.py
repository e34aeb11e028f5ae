"""``hcs-gym demo`` (``make demo``): the article end to end on the shipped recordings.

1. **Models** - an HCS model (cascade network, NDEKF) of a smooth and of a discontinuous driver
   (default stan and oliver) is trained on its shipped demonstrations by the one recipe of
   :mod:`agents.compare.recipes` (``recordings/<driver>-train-v0`` + ``-perturbed-v0``; n_s = n_c = 2,
   tau = 1, delay = the driver's control delay, 10 hidden units at most, the steering deadband read
   off the recordings); the held-out open-loop e_RMS is printed, the models are saved under
   ``models/`` (``hcs-gym rollout`` drives them).
2. **Rollouts** - each model drives the three unseen test roads (200-202) from the held-out
   recordings' start; one summary row per model (rollouts, completed, mean duration and speed).
3. **Table 3** - :func:`hcs_gym.similarity_study.run_study`: sigma between every driver's
   recordings, its held-out recordings and the models' rollouts; the fidelity table (ceiling, own
   model, closest other model); the model rollouts; the classification of the 15 held-out runs by
   sigma beside the Bayes classifiers on aggregate statistics. Files under ``similarity/``.
4. **Skill criteria** - :func:`hcs_gym.evaluation.evaluate` of each driver (the preset with the test
   recordings' motor-noise seed 2) and of each model on the test roads: means over the three roads,
   ``skill_criteria.csv``.
5. **Fig. 5** - recorded against model commands (steering, P_f) on the same test road from the same
   start, driver left and model right (:func:`hcs_gym.similarity_study.traces.plot_commands`):
   ``<driver>_commands.png``; printed: the RMS and largest commands of both traces.
6. **Fig. 9** - each model's stability map: s-curves of radii ``--radii`` entered at ``--speeds``
   (:func:`hcs_gym.evaluation.stability_profile`): ``<driver>_model_stability.png``.

Everything goes under ``--out`` (default runs/demo); the paths of the files written are printed at the
end. ``hcs-gym replay`` draws any recording.
"""

from __future__ import annotations

import argparse
import itertools
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from agents.commands._options import (
    DURATION_S,
    MAX_LENGTH_M,
    PRESET_NAMES,
    add_out_argument,
    add_quiet_argument,
    add_recipe_training_arguments,
    float_in,
    listing,
    speed_mps,
)
from agents.commands._outputs import check_writable_dir

HELP = "the article end to end: train HCS models, Table 3, skill criteria, Fig. 5 traces, Fig. 9 maps"

DEFAULT_DRIVERS = ("stan", "oliver")
DEFAULT_RADII_M = (10.0, 20.0, 40.0, 80.0, 160.0)
DEFAULT_SPEEDS_MPS = (10.0, 20.0, 30.0, 40.0)
TEST_NOISE_SEED = 2
"""Motor-noise seed of the shipped test recordings (``recordings/make_recordings.py``)."""
CRITERIA_SHOWN = (
    ("completed", "completed"),
    ("avg speed m/s", "average_speed_mps"),
    ("energy kJ/km", "energy_kJ_per_km"),
    ("RMS offset m", "rms_offset_m"),
    ("max |a_lat| m/s^2", "max_abs_lat_accel_mps2"),
    ("max |a_lon| m/s^2", "max_abs_lon_accel_mps2"),
    ("tight-turn speed m/s", "tight_mean_speed_mps"),
    ("RMS steer rad", "rms_steer_rad"),
    ("RMS steer rate rad/s", "rms_steer_rate_radps"),
    ("RMS force N", "rms_force_N"),
    ("steer jumps", "steer_jumps"),
    ("force jumps", "force_jumps"),
)
"""(column title, :data:`hcs_gym.evaluation.CRITERIA` name) of the printed skill-criteria table."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--drivers",
        nargs="+",
        default=list(DEFAULT_DRIVERS),
        metavar="NAME",
        help=f"presets to model, of: {listing(PRESET_NAMES)}",
    )
    add_recipe_training_arguments(parser)
    parser.add_argument(
        "--radii",
        type=float_in(0.0, MAX_LENGTH_M, "m", lo_open=True),
        nargs="+",
        default=list(DEFAULT_RADII_M),
        metavar="M",
        help="s-curve radii, m",
    )
    parser.add_argument(
        "--speeds",
        type=speed_mps,
        nargs="+",
        default=list(DEFAULT_SPEEDS_MPS),
        metavar="V",
        help="s-curve start speeds, m/s",
    )
    parser.add_argument(
        "--trace-seconds", type=DURATION_S, default=60.0, metavar="S", help="length of the Fig. 5 traces, s"
    )
    add_out_argument(parser, "output directory", default=Path("runs/demo"))
    add_quiet_argument(parser)


def train_models(
    drivers: Sequence[str], hidden: int | None, seed: int, out: Path, progress: bool
) -> tuple[dict[str, Any], list[Path]]:
    """driver -> its fitted HCS model (the recipe), each saved as ``out/models/<driver>.npz``; prints
    the fit time, network size and held-out open-loop e_RMS."""
    from agents.compare.recipes import preset_agent, shipped_demonstrations
    from hcs_gym.recording.shipped import shipped_dataset

    models, paths = {}, []
    (out / "models").mkdir(parents=True, exist_ok=True)
    for driver in drivers:
        agent = preset_agent(
            driver,
            random_state=seed,
            verbose=progress,
            **({} if hidden is None else {"max_hidden_units": hidden}),
        )
        start = time.perf_counter()
        agent.fit(shipped_demonstrations(driver))
        fit_s = time.perf_counter() - start
        rms = agent.open_loop_rms(shipped_dataset(driver, "test"))
        print(
            f"{driver}'s HCS model: {agent.describe()}; fit {fit_s:.1f} s; held-out open-loop e_RMS "
            f"{rms[0] * 1e3:.2f} mrad, {rms[1]:.0f} N"
        )
        models[driver] = agent
        paths.append(agent.save(out / "models" / f"{driver}.npz"))
    return models, paths


def skill_table(drivers: Sequence[str], models: Mapping[str, Any], roads: Sequence[Any]) -> Any:
    """One row per driver and per model: completion and the means of :data:`CRITERIA_SHOWN` over
    ``roads`` (a :class:`hcs_gym.evaluation.Table`)."""
    from agents.scripted import preset
    from hcs_gym.evaluation import Table, evaluate
    from hcs_gym.similarity_study import model_label

    policies = {d: preset(d, seed=TEST_NOISE_SEED) for d in drivers}
    policies.update({model_label(d): m for d, m in models.items()})
    rows = []
    for name, policy in policies.items():
        table = evaluate(policy, list(roads), n_jobs=1, progress=False)
        rows.append({"policy": name, **{title: table.statistic(c, "mean") for title, c in CRITERIA_SHOWN}})
    return Table.from_rows(rows)


def rollouts_summary(rollouts: Mapping[str, Sequence[Any]]) -> Any:
    """One row per model: its rollouts, how many reached the road's end, their mean duration (s) and
    the mean over rollouts of their mean v_eta (m/s) (a :class:`hcs_gym.evaluation.Table`)."""
    import numpy as np

    from hcs_gym.evaluation import Table

    rows = []
    for runs in rollouts.values():
        driven = [run for run in runs if run.n_steps]
        rows.append(
            {
                "model": runs[0].source,
                "rollouts": len(runs),
                "completed": sum(run.end_reason == "road_end" for run in runs),
                "mean_time_s": float(np.mean([run.n_steps * run.dt_s for run in runs])),
                "mean_v_eta_mps": float(np.mean([run.states[:, 1].mean() for run in driven]))
                if driven
                else float("nan"),
            }
        )
    return Table.from_rows(rows)


def traces_summary(pairs: Sequence[tuple[Any, Any]], seconds: float) -> Any:
    """Two rows per (recorded, model) pair of Fig. 5: who drove, the road, the trace's length (s), the
    RMS and largest |delta| (rad) and the RMS P_f (N) of the commands drawn."""
    import numpy as np

    from hcs_gym.evaluation import Table
    from hcs_gym.layout import DT_S
    from hcs_gym.similarity_study.traces import trace_commands

    rows = []
    for recorded, model in pairs:
        for run, who in ((recorded, recorded.driver), (model, model.source)):
            commands = trace_commands(run, seconds)
            steer, force = (commands if len(commands) else np.full((1, 2), np.nan)).T
            rows.append(
                {
                    "commands of": who,
                    "road": run.road,
                    "time_s": len(commands) * DT_S,
                    "rms_steer_rad": float(np.sqrt(np.mean(steer**2))),
                    "max_abs_steer_rad": float(np.abs(steer).max()),
                    "rms_force_N": float(np.sqrt(np.mean(force**2))),
                }
            )
    return Table.from_rows(rows)


def stability_maps(
    models: Mapping[str, Any], radii: Sequence[float], speeds: Sequence[float], out: Path, progress: bool
) -> list[Path]:
    """Fig. 9: each model's s-curve success map as ``out/<driver>_model_stability.png``; prints the grid."""
    from hcs_gym.evaluation import stability_profile

    paths = []
    for driver, model in models.items():
        path = out / f"{driver}_model_stability.png"
        profile = stability_profile(
            model, radii, speeds, png_path=path, title=f"stability: {driver}'s HCS model", progress=progress
        )
        print(
            f"\n{driver}'s HCS model, s-curves: {profile.success.sum()} of {profile.success.size} completed"
        )
        print(profile.to_markdown())
        paths.append(path)
    return paths


def check_arguments(args: argparse.Namespace) -> list[str]:
    """The drivers, after checking every argument before any work; ValueError naming the bad one."""
    from agents.compare.recipes import check_preset

    drivers = [check_preset(d) for d in args.drivers]
    if len(set(drivers)) != len(drivers):
        raise ValueError(f"--drivers lists a driver twice: {drivers}")
    for name, grid in (("--radii", args.radii), ("--speeds", args.speeds)):
        if any(b <= a for a, b in itertools.pairwise(grid)):
            raise ValueError(f"{name} must be strictly increasing, got {grid}")
    return drivers


def run(args: argparse.Namespace) -> int:
    from agents.scripted import PRESETS
    from hcs_gym.recording.shipped import shipped_dataset
    from hcs_gym.similarity_study import format_study, load_driver_runs, model_rollouts, run_study, save_study
    from hcs_gym.similarity_study.traces import plot_commands

    start = time.perf_counter()
    drivers = check_arguments(args)
    check_writable_dir(args.out, "--out")
    out: Path = args.out
    progress = not args.quiet
    references = load_driver_runs([shipped_dataset(d, "train") for d in PRESETS])
    held_out = load_driver_runs([shipped_dataset(d, "test") for d in PRESETS])
    print(f"== 1. HCS models of {', '.join(drivers)} (shipped demonstrations)")
    models, paths = train_models(drivers, args.hidden, args.train_seed, out, progress)
    print("\n== 2. model rollouts on the unseen test roads 200-202")
    rollouts = model_rollouts(models, references, held_out, progress=progress)
    print(rollouts_summary(rollouts).to_markdown(digits=4))
    print("\n== 3. similarity (Table 3), fidelity and driver classification")
    result = run_study(references, held_out, rollouts)
    print(format_study(result))
    paths += save_study(result, out / "similarity")
    print("\n== 4. skill criteria on the unseen test roads (means over 3 roads)")
    roads = [dict(run.road_spec) for run in held_out[drivers[0]]]
    criteria = skill_table(drivers, models, roads)
    print(criteria.to_markdown(digits=4))
    paths.append(criteria.to_csv(out / "skill_criteria.csv"))
    print("\n== 5. Fig. 5: recorded vs model commands")
    pairs = [(held_out[driver][0], rollouts[driver][0]) for driver in drivers]
    print(traces_summary(pairs, args.trace_seconds).to_markdown(digits=4))
    for driver, (recorded, model) in zip(drivers, pairs, strict=True):
        paths.append(plot_commands(recorded, model, args.trace_seconds, out / f"{driver}_commands.png"))
    print("\n== 6. Fig. 9: stability maps of the models")
    paths += stability_maps(models, args.radii, args.speeds, out, progress)
    print("\nwrote:")
    for path in paths:
        print(f"  {path}")
    print(f"demo done in {time.perf_counter() - start:.0f} s")
    return 0
