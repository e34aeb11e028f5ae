"""Good vs. bad virtual teachers: headless apprentices taught by HCS models (the article's "Skill Transfer").

Teachers (``--teachers``): the HCS models of presets (:func:`agents.compare.recipes.preset_agent`
fitted on :func:`~agents.compare.recipes.shipped_demonstrations`; stan and tom by default) and a
deliberately poor one, ``short``: stan's recipe fitted on the first 12 s (600 samples) of one of its
demonstrations - too little data. Models are cached in ``--out``; each teacher's profile
(lambda_Gamma fitted on its own rollouts with the study settings, its own p, the novelty summary:
:mod:`agents.teaching.profile`) is saved beside it.

Apprentices (:mod:`agents.teaching.apprentice`): ``learner`` (the default worse law, learning by
RLS), ``learner-b`` (another worse law: on/off pedals, a steering dead band, 0.25 s delay, learning)
and ``follower`` (the default law, follow-only: no updates). Every learner is taught by every
teacher and by none (the baseline: the advice never shown, p still measured against stan's
lambda_Gamma); the follower by the preset teachers.

Schedule (:func:`agents.teaching.loop.schedule`): ``--episodes`` roads of ``--road-length`` (1 km)
from seed 1000, the advice on for ``--on`` episodes then off for one (on the road of the episode
before), from 20 m/s, each at most road length / 12.5 m/s long (a car that crawls ends as
time_limit). p of eq. (39) over windows of 50 symbols, each episode's mean; the teacher's own p on
the same road (the teacher driving it alone) makes it relative: "learned" = p >= 0.8 x the teacher's
own p. After every advice-off episode the apprentice's prediction alone (theta frozen, no advice)
drives ``--eval-roads`` (10) unseen roads of the same length (from ``--eval-road-seed`` 5000): its
completion (the share of those roads it drives to the end) and skill criteria. The apprentice's
settings were chosen with ``--teachers stan --episodes 12 --eval-road-seed 1100 --eval-roads 30``
(roads of the training stream that no schedule of fewer than 100 episodes drives), never on the
unseen roads (docs/teaching.md).

Reported per pair: episodes until "learned" (first advice-on episode at >= 0.8 x the teacher's p),
until it completes a road with the advice off, until >= 90 % completion alone on the unseen roads;
the ratio p(advice off) / p(advice on, same road) at the first and the last switch-off; completion
and skill criteria alone after training. Per teacher: its own completion and skill criteria on the
unseen roads, and which criteria separate the good teachers (their learner reached "learned" and,
alone, completes :data:`GOOD_GAIN` = 50 points more of the unseen roads than the untaught one) from
the bad. Figures to reach: with a good teacher the learner reaches "learned" and keeps >= 0.9 of its
p when the advice is off, the follower loses > 30 %; the good teacher brings the learner to >= 90 %
completion in fewer episodes than no teacher.

    .venv/bin/python experiments/teachers.py [--episodes 16] [--on 3] [--eval-roads 10] [--jobs 2]
"""

from __future__ import annotations

import dataclasses
import math
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from agents.compare.recipes import preset_agent, shipped_demonstrations
from agents.scripted import DriverParams
from agents.teaching.advice import Advisor
from agents.teaching.apprentice import APPRENTICE_PARAMS, Apprentice
from agents.teaching.coach import LEARNED_FRACTION, Coach
from agents.teaching.loop import EpisodeOutcome, schedule, teach
from agents.teaching.profile import mean_p, teacher_profile
from agents.teaching.runs import episode_of
from agents.teaching.teachers import load_teacher
from hcs_gym.evaluation import evaluate
from hcs_gym.recording import DriverInfo, EpisodeRun, load
from hcs_gym.recording.recorder import random_road_options
from hcs_gym.reporting import add_out_argument, machine_line, markdown_table, script_parser

ROAD_SEED = 1000
EVAL_ROAD_SEED = 5000
ROAD_LENGTH_M = 1000.0
SPEED_MPS = 20.0
MIN_MEAN_SPEED_MPS = 12.5
"""The time limit of every episode: the road at this mean speed (a crawling car ends as time_limit)."""
SHORT_SAMPLES = 600
"""The poor teacher's training samples (12 s of one demonstration)."""
COMPLETION_TARGET = 0.9
GOOD_GAIN = 0.5
"""A good teacher's learner completes, alone after training, this much more of the unseen roads than the
apprentice no teacher taught."""
KEEP_TARGET = 0.9
"""A learner's p with the advice off must stay within 10 % (>= 0.9 x with it)."""
DROP_TARGET = 0.7
"""A follower's p with the advice off must drop by more than 30 % (< 0.7 x with it)."""
APPRENTICE_B = DriverParams(
    delay_steps=12,
    tau_steps=2,
    order=1,
    lookahead_time_s=0.6,
    preferred_speed_mps=31.0,
    lat_accel_mps2=6.5,
    brake_decel_mps2=4.0,
    steer_deadband_rad=0.01,
    pedal="on_off",
    steer_noise_rad=0.004,
    force_noise_n=300.0,
)
APPRENTICES: dict[str, tuple[DriverParams, bool]] = {
    "learner": (APPRENTICE_PARAMS, True),
    "learner-b": (APPRENTICE_B, True),
    "follower": (APPRENTICE_PARAMS, False),
}
CRITERIA = ("energy_kJ_per_km", "rms_offset_m", "average_speed_mps", "max_abs_lat_accel_mps2", "steer_jumps")


def _short(episode: Any, n: int) -> Any:
    """The first ``n`` steps of a recorded episode."""
    infos = {key: values[: n + 1] for key, values in episode.infos.items()}
    intended = None if episode.intended_commands is None else episode.intended_commands[:n]
    return dataclasses.replace(
        episode,
        states=episode.states[:n],
        commands=episode.commands[:n],
        observations=episode.observations[: n + 1],
        poses=episode.poses[: n + 1],
        intended_commands=intended,
        rewards=episode.rewards[:n],
        infos=infos,
    )


def teacher_file(name: str, out: Path) -> Path:
    """The teacher's model file in ``out`` (fitted once, then reused)."""
    path = out / f"{name}.npz"
    if path.is_file():
        return path
    if name == "short":
        first = load(shipped_demonstrations("stan")[0])[0]
        agent = preset_agent("stan").fit([_short(first, SHORT_SAMPLES)])
    else:
        agent = preset_agent(name).fit(shipped_demonstrations(name))
    out.mkdir(parents=True, exist_ok=True)
    return agent.save(path)


def own_p(path: Path, seeds: list[int], road_length_m: float) -> dict[int, float]:
    """The teacher's own mean p on each road (it drives the road alone, from the apprentices' speed)."""
    import gymnasium as gym

    import hcs_gym

    teacher = load_teacher(path)
    profile = teacher_profile(teacher, path.parent)
    env = gym.make(hcs_gym.ENV_ID, **env_kwargs(road_length_m))
    values = {}
    try:
        for seed in sorted(set(seeds)):
            run = EpisodeRun(env, teacher.policy, random_road_options(seed, road_length_m), reset_seed=seed)
            run.play()
            episode = episode_of(run, DriverInfo(teacher.name, "model"))
            values[seed] = mean_p(profile.reference, [episode], profile.window_symbols)
    finally:
        env.close()
    return values


def env_kwargs(road_length_m: float) -> dict[str, float]:
    """Start speed and time limit of every episode of the experiment."""
    return {"speed_mps": SPEED_MPS, "time_limit_s": road_length_m / MIN_MEAN_SPEED_MPS}


def evaluate_kwargs(road_length_m: float) -> dict[str, Any]:
    """:func:`hcs_gym.evaluation.evaluate`'s start speed and env arguments of the experiment."""
    kwargs = env_kwargs(road_length_m)
    return {"speed_mps": kwargs.pop("speed_mps"), "env_kwargs": kwargs}


def unseen_roads(first_seed: int, n_roads: int, road_length_m: float) -> list[Any]:
    """The road specs of the ``n_roads`` roads "alone" is measured on, from ``first_seed``."""
    return [random_road_options(first_seed + i, road_length_m)["road"] for i in range(n_roads)]


def alone(policy: Any, roads: list[Any], road_length_m: float) -> dict[str, float]:
    """Completion (share of ``roads``) and mean skill criteria of ``policy`` driving each road alone."""
    kwargs = evaluate_kwargs(road_length_m)
    table = evaluate(policy, roads, seeds=(0,), n_jobs=1, progress=False, **kwargs)
    result = {"completion": float(table.completion_rate)}
    for name in CRITERIA:
        values = np.asarray(table[name], dtype=float)
        result[name] = float(np.nanmean(values)) if np.isfinite(values).any() else math.nan
    return result


def run_pair(job: tuple[str, str | None, dict[str, Path], dict[str, Any]]) -> dict[str, Any]:
    """Teach one apprentice with one teacher (None: no teacher); everything the tables need.
    ``settings``: episodes, on, eval (roads), eval_seed (the first), length (m) and teacher_p (teacher ->
    road seed -> p)."""
    apprentice_name, teacher_name, files, settings = job
    length = settings["length"]
    start = time.perf_counter()
    measured_by = teacher_name or "stan"
    teacher = load_teacher(files[measured_by])
    profile = teacher_profile(teacher, files[measured_by].parent)
    coach = Coach(Advisor([teacher]), profile, show_path=False)
    params, learn = APPRENTICES[apprentice_name]
    apprentice = Apprentice(coach, learn=learn, params=params, seed=7)
    seeds, scheduled = schedule(settings["episodes"], settings["on"], ROAD_SEED)
    flags = scheduled if teacher_name is not None else [False] * len(scheduled)
    eval_roads = unseen_roads(settings["eval_seed"], settings["eval"], length)
    outcomes: list[EpisodeOutcome] = []
    checkpoints: list[tuple[int, dict[str, float]]] = []
    for episode, (seed, on) in enumerate(zip(seeds, flags, strict=True)):
        outcomes += teach(apprentice, coach, [seed], [on], road_length_m=length, **env_kwargs(length))
        if not scheduled[episode] or episode == len(seeds) - 1:
            if teacher_name is None and checkpoints:  # no advice: theta stays 0, the same law every time
                checkpoints.append((episode + 1, checkpoints[-1][1]))
            else:
                checkpoints.append((episode + 1, alone(apprentice.frozen(), eval_roads, length)))
    teacher_p = settings["teacher_p"][measured_by]
    return {
        "apprentice": apprentice_name,
        "teacher": teacher_name or "none",
        "outcomes": [
            {
                "seed": o.road_seed,
                "on": o.advice_on,
                "completed": o.completed,
                "fraction": o.criteria["distance_m"] / length,
                "p": o.p_mean,
                "p_values": o.p_values,
                "relative_p": o.p_mean / teacher_p[o.road_seed] if teacher_p[o.road_seed] > 0 else math.nan,
            }
            for o in outcomes
        ],
        "checkpoints": checkpoints,
        "updates": apprentice.updates,
        "seconds": time.perf_counter() - start,
    }


def teacher_criteria(path: Path, roads: list[Any], road_length_m: float) -> dict[str, float]:
    """The teacher's own completion and skill criteria on the unseen roads."""
    return alone(load_teacher(path).policy, roads, road_length_m)


def first(values: list[bool]) -> int | None:
    """1-based index of the first True, or None."""
    return next((i + 1 for i, value in enumerate(values) if value), None)


def same_stretch_ratio(on: list[float], off: list[float]) -> float:
    """Mean p with the advice off over mean p with it on, over the same windows of the same road (an
    advice-off run that ends early is compared with the same first stretch of the road); NaN when the
    run with the advice off ended before its first window."""
    n = min(len(on), len(off))
    return float(np.mean(off[:n]) / np.mean(on[:n])) if n and np.mean(on[:n]) > 0 else math.nan


def summarise(result: dict[str, Any]) -> dict[str, Any]:
    """Episodes to learned / to a completed road alone / to >= 90 % alone, p ratios, final alone."""
    outcomes = result["outcomes"]
    learned = first([o["on"] and o["relative_p"] >= LEARNED_FRACTION for o in outcomes])
    if result["teacher"] == "none":
        learned = first([o["relative_p"] >= LEARNED_FRACTION for o in outcomes])
    completes = first([(not o["on"]) and o["completed"] for o in outcomes])
    ninety = next((k for k, c in result["checkpoints"] if c["completion"] >= COMPLETION_TARGET), None)
    ratios = [
        same_stretch_ratio(outcomes[i - 1]["p_values"], outcomes[i]["p_values"])
        for i in range(1, len(outcomes))
        if not outcomes[i]["on"] and outcomes[i - 1]["on"]
    ]
    return {
        "learned": learned,
        "completes": completes,
        "ninety": ninety,
        "first_ratio": ratios[0] if ratios else math.nan,
        "last_ratio": ratios[-1] if ratios else math.nan,
        "final": result["checkpoints"][-1][1],
    }


def _plot(results: list[dict[str, Any]], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8, 3.6), dpi=100)
    for result in results:
        if result["apprentice"] == "learner-b":
            continue
        values = [o["relative_p"] for o in result["outcomes"]]
        label = f"{result['apprentice']} / {result['teacher']}"
        line = ax.plot(np.arange(1, len(values) + 1), values, marker=".", label=label)[0]
        off = [i + 1 for i, o in enumerate(result["outcomes"]) if not o["on"]]
        ax.plot(off, [values[i - 1] for i in off], "o", mfc="none", color=line.get_color(), ms=9)
    ax.axhline(LEARNED_FRACTION, color="0.3", ls="--", lw=1, label="learned (0.8)")
    ax.set_xlabel("episode (hollow: advice off)")
    ax.set_ylabel("p / teacher's own p, same road")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    curves = out / "p_per_episode.png"
    fig.savefig(curves)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 3.2), dpi=100)
    for result in results:
        if result["apprentice"] == "follower":
            continue
        steps = [k for k, _ in result["checkpoints"]]
        ax.plot(
            steps,
            [c["completion"] for _, c in result["checkpoints"]],
            marker="o",
            label=f"{result['apprentice']} / {result['teacher']}",
        )
    ax.axhline(COMPLETION_TARGET, color="0.3", ls="--", lw=1)
    ax.set_xlabel("training episodes")
    ax.set_ylabel("completion alone, unseen roads")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    completion = out / "completion_alone.png"
    fig.savefig(completion)
    plt.close(fig)
    return [curves, completion]


def _cell(value: Any, digits: int = 2) -> str:
    if value is None:
        return "never"
    if isinstance(value, float):
        return "—" if math.isnan(value) else f"{value:.{digits}f}"
    return str(value)


def main() -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--teachers", nargs="+", default=["stan", "tom", "short"])
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--on", type=int, default=3, help="advice-on episodes before each off one")
    parser.add_argument("--eval-roads", type=int, default=10, help="unseen roads of 'alone'")
    parser.add_argument(
        "--eval-road-seed",
        type=int,
        default=EVAL_ROAD_SEED,
        help="the first of them (the apprentice's settings were chosen with 1100: docs/teaching.md)",
    )
    parser.add_argument("--road-length", type=float, default=ROAD_LENGTH_M, help="m, every road")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--plots", type=Path, default=Path("docs/teaching"), help="where the PNGs go")
    add_out_argument(parser, "runs/teachers", "where the teachers' models and profiles are kept")
    args = parser.parse_args()
    start = time.perf_counter()
    print(f"at the start: {machine_line()}", flush=True)
    files = {name: teacher_file(name, args.out) for name in args.teachers}
    if "stan" not in files:
        files["stan"] = teacher_file("stan", args.out)
    for path in files.values():
        teacher_profile(load_teacher(path), path.parent)  # fitted once, saved beside the model
    presets = [name for name in args.teachers if name != "short"]
    seeds, _ = schedule(args.episodes, args.on, ROAD_SEED)
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        names = list(files)
        measured = pool.map(
            own_p, [files[n] for n in names], [seeds] * len(names), [args.road_length] * len(names)
        )
        teacher_p = dict(zip(names, measured, strict=True))
        settings = {
            "episodes": args.episodes,
            "on": args.on,
            "eval": args.eval_roads,
            "eval_seed": args.eval_road_seed,
            "length": args.road_length,
            "teacher_p": teacher_p,
        }
        jobs = [("learner", t, files, settings) for t in [*args.teachers, None]]
        jobs += [
            ("learner-b", t, files, settings) for t in [presets[0], *args.teachers[len(presets) :], None]
        ]
        jobs += [("follower", presets[0], files, settings)]
        futures = {pool.submit(run_pair, job): k for k, job in enumerate(jobs)}
        done: dict[int, dict[str, Any]] = {}
        for future in as_completed(futures):
            result = done[futures[future]] = future.result()
            s = summarise(result)
            print(
                f"done: {result['apprentice']} / {result['teacher']}: learned {_cell(s['learned'])}, "
                f"p off/on {_cell(s['last_ratio'])}, 90 % alone {_cell(s['ninety'])}, "
                f"alone {s['final']['completion']:.0%} ({result['seconds']:.0f} s)",
                flush=True,
            )
        results = [done[k] for k in range(len(jobs))]
        roads = unseen_roads(args.eval_road_seed, args.eval_roads, args.road_length)
        own = dict(
            zip(
                args.teachers,
                pool.map(
                    teacher_criteria,
                    [files[n] for n in args.teachers],
                    [roads] * len(args.teachers),
                    [args.road_length] * len(args.teachers),
                ),
                strict=True,
            )
        )
    rows = []
    summaries = {}
    for result in results:
        s = summarise(result)
        summaries[(result["apprentice"], result["teacher"])] = s
        final = s["final"]
        rows.append(
            [
                result["apprentice"],
                result["teacher"],
                _cell(s["learned"]),
                _cell(s["completes"]),
                _cell(s["ninety"]),
                _cell(s["first_ratio"]),
                _cell(s["last_ratio"]),
                f"{final['completion']:.0%}",
                _cell(final["energy_kJ_per_km"], 0),
                _cell(final["rms_offset_m"]),
                _cell(final["average_speed_mps"], 1),
                _cell(final["max_abs_lat_accel_mps2"]),
                f"{result['seconds']:.0f}",
            ]
        )
    columns = [
        "apprentice",
        "teacher",
        "ep. to learned",
        "ep. to a road alone",
        "ep. to 90 % alone",
        "p off/on first",
        "p off/on last",
        "completion alone",
        "energy kJ/km",
        "RMS offset m",
        "speed m/s",
        "max lat m/s^2",
        "wall s",
    ]
    print(
        f"\nTeaching: {args.episodes} episodes, advice on {args.on} then off 1; alone = {args.eval_roads} "
        f"unseen roads after training; every road {args.road_length:g} m\n"
    )
    print(markdown_table(rows, columns, "ll" + "r" * (len(columns) - 2)))
    baseline = summaries[("learner", "none")]["final"]["completion"]
    good = [
        t
        for t in args.teachers
        if summaries[("learner", t)]["learned"] is not None
        and summaries[("learner", t)]["final"]["completion"] >= baseline + GOOD_GAIN
    ]
    bad = [t for t in args.teachers if t not in good]
    print(
        "\nThe teachers alone on the same unseen roads (good: their learner reached learned and, alone, "
        f"completes >= {baseline + GOOD_GAIN:.0%} of them)\n"
    )
    teacher_rows = [
        [
            name,
            "good" if name in good else "bad",
            f"{own[name]['completion']:.0%}",
            *(_cell(own[name][c]) for c in CRITERIA),
        ]
        for name in args.teachers
    ]
    print(markdown_table(teacher_rows, ["teacher", "verdict", "completion", *CRITERIA], "ll" + "r" * 6))
    separating = []
    for criterion in ("completion", *CRITERIA):
        if good and bad:
            g, b = [own[t][criterion] for t in good], [own[t][criterion] for t in bad]
            if min(g) > max(b) or max(g) < min(b):
                separating.append(criterion)
    print(f"\ncriteria that separate good {good} from bad {bad} teachers: {separating or 'none'}")
    checks = []
    for teacher in [t for t in presets if t in good] or presets[:1]:
        learner, follower = summaries[("learner", teacher)], summaries.get(("follower", teacher))
        none = summaries[("learner", "none")]
        checks.append(
            f"{teacher}: learner reaches learned: {learner['learned'] is not None} "
            f"(episode {_cell(learner['learned'])})"
        )
        checks.append(
            f"{teacher}: learner keeps p with the advice off (last off/on {_cell(learner['last_ratio'])}"
            f" >= {KEEP_TARGET}): {learner['last_ratio'] >= KEEP_TARGET}"
        )
        if follower is not None:
            checks.append(
                f"{teacher}: follower's p drops (last off/on {_cell(follower['last_ratio'])} < "
                f"{DROP_TARGET}): {follower['last_ratio'] < DROP_TARGET}"
            )
        faster = learner["ninety"] is not None and (
            none["ninety"] is None or learner["ninety"] < none["ninety"]
        )
        checks.append(
            f"{teacher}: >= 90 % alone after {_cell(learner['ninety'])} episodes, no teacher "
            f"{_cell(none['ninety'])}: fewer {faster}"
        )
    print("\nFigures to reach\n\n" + "\n".join(f"* {line}" for line in checks))
    for path in _plot(results, args.plots):
        print(f"plot: {path}")
    print(f"\nat the end: {machine_line()}; {time.perf_counter() - start:.0f} s in all")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
