"""hcs-gym compare: every row and column on a tiny budget, the cache, given models, the thesis, bad input."""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from filelock import FileLock  # a dependency of torch

from agents.cli import main
from agents.compare import compare, thesis_verdicts
from agents.compare.budget import BUDGETS
from agents.compare.recipes import shipped_demonstrations
from agents.compare.scoring import similarity_drives
from agents.compare.training import Entry, ModelCache, bc_entry, hcs_entry, rl_entry, training_data
from agents.rl.policy_file import POLICY_FILE, POLICY_FORMAT, POLICY_FORMAT_VERSION
from agents.scripted import PRESETS
from hcs_gym.evaluation import Table
from hcs_gym.files import read_model_file, write_model_file
from hcs_gym.recording.shipped import shipped_recordings_dir
from hcs_gym.similarity_study import load_driver_runs

PRESETS_RUN, SEEDS = ("stan", "oliver"), (0, 1)
HUMANS = tuple(PRESETS)
COLUMNS = [
    "policy",
    "kind",
    "driver",
    "seed",
    "completion_rate",
    "average_speed_mps",
    "rms_offset_m",
    "energy_kJ_per_km",
    "max_abs_lat_accel_mps2",
    "rms_steer_rate_radps",
    "rms_force_rate_Nps",
    *(f"sigma_{h}" for h in HUMANS),
    "stability_completed",
    "train_wall_s",
    "samples",
    "experience_s",
    "origin",
]


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory: pytest.TempPathFactory, worker_id: str) -> tuple[Path, str]:
    """One tiny comparison shared by every test and every pytest-xdist worker (the xdist recipe: the
    first worker to take the lock runs it, the others read its files). Tests only read ``out``."""
    root = tmp_path_factory.getbasetemp()
    root = root if worker_id == "master" else root.parent
    out = root / "compare-tiny" / "runs"
    argv = ["compare", "--budget", "tiny", "--presets", *PRESETS_RUN, "--seeds", *map(str, SEEDS)]
    argv += ["--out", str(out), "--quiet"]
    done = root / "compare-tiny.done"
    with FileLock(str(root / "compare-tiny.lock")):
        if not done.exists():
            assert main(argv) == 0
            done.touch()
    return out, " ".join(argv)


def test_tiny_compare_writes_every_column_and_row(tiny_run: tuple[Path, str]) -> None:
    out, _ = tiny_run
    table = Table.from_csv(out / "compare.csv")
    assert list(table.names) == COLUMNS
    expected = {(f"{p} (scripted)", s) for p in PRESETS_RUN for s in SEEDS}
    expected |= {(f"{kind} {p}", s) for kind in ("HCS", "BC") for p in PRESETS_RUN for s in SEEDS}
    expected |= {(algo, s) for algo in ("PPO", "SAC") for s in SEEDS}
    rows = list(zip(table["policy"].tolist(), table["seed"].tolist(), strict=True))
    assert len(rows) == len(expected) and set(rows) == expected
    kind = table["kind"]
    scripted = kind == "scripted"
    assert np.all(table["train_wall_s"][scripted] == 0) and np.all(table["samples"][scripted] == 0)
    assert np.all(table["train_wall_s"][~scripted] > 0) and np.all(table["samples"][~scripted] > 0)
    imitation = np.isin(kind, ("hcs", "bc"))
    assert np.allclose(table["experience_s"][imitation], 0.02 * table["samples"][imitation])
    rl = np.isin(kind, ("ppo", "sac"))
    assert np.allclose(table["experience_s"][rl], 0.1 * table["samples"][rl])  # action_repeat 5
    assert np.all(table["completion_rate"][scripted] == 1.0)  # the presets finish the 300 m road
    assert np.all((table["completion_rate"] >= 0) & (table["completion_rate"] <= 1))
    assert np.all((table["stability_completed"] >= 0) & (table["stability_completed"] <= 1))
    for human in HUMANS:  # every policy that drives long enough has a sigma to every human
        assert np.all(np.isfinite(table[f"sigma_{human}"][scripted]))


def test_report_files_thesis_and_ceiling(tiny_run: tuple[Path, str]) -> None:
    out, _ = tiny_run
    for name in (
        "sigma.png",
        "completion.png",
        "stability.png",
        "similarity_matrix.png",
        "stability/ppo_seed_1.png",
    ):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    markdown = (out / "compare.md").read_text()
    assert "hcs-gym compare --budget tiny" in markdown and "| policy | kind | driver | seed |" in markdown
    for driver in PRESETS_RUN:
        assert f"- {driver}: HCS {driver} sigma " in markdown
    table, means = Table.from_csv(out / "compare.csv"), Table.from_csv(out / "compare_means.csv")
    assert means["policy"].tolist() == list(dict.fromkeys(table["policy"].tolist()))
    assert np.all(means["seeds"] == len(SEEDS))
    for name, speed in zip(means["policy"], means["average_speed_mps"], strict=True):
        assert speed == pytest.approx(np.mean(table["average_speed_mps"][table["policy"] == name]))
    verdicts = Table.from_csv(out / "verdict.csv")
    assert verdicts["driver"].tolist() == list(PRESETS_RUN)
    matrix = Table.from_csv(out / "similarity_matrix.csv")
    groups = matrix["group"].tolist()
    for driver, ceiling in zip(verdicts["driver"], verdicts["ceiling_sigma"], strict=True):
        assert ceiling == matrix[f"{driver} (held-out)"][groups.index(driver)]
    assert all(
        t.startswith(("holds for every seed", "holds on the seed means", "does not hold"))
        for t in verdicts["thesis"]
    )


def test_cached_models_are_reused_and_given_models_replace_training(
    tiny_run: tuple[Path, str], tmp_path: Path
) -> None:
    out = tmp_path / "again"
    shutil.copytree(tiny_run[0], out)  # a run of its own: the shared one stays as it was
    first = {(r["policy"], r["seed"]): r for r in Table.from_csv(out / "compare.csv").rows()}
    assert (out / "models/tiny/hcs-stan-seed0.npz").is_file()
    assert (out / "models/tiny/ppo-256-seed0" / POLICY_FILE).is_file()
    bc_file = out / "models/tiny/bc-stan-seed0.npz"
    result = compare(
        ["stan"], budget="tiny", out_dir=out, seeds=[0], bc_models=[f"stan={bc_file}"], progress=False
    )
    origins = {entry.label: entry.origin for entry in result.entries}
    assert origins == {
        "stan (scripted) seed 0": "preset",
        "HCS stan seed 0": "cached",
        "BC stan seed 0": str(bc_file),
        "PPO seed 0": "cached",
        "SAC seed 0": "cached",
    }
    for row in result.table.rows():  # same models, same roads: the same scores, bit for bit
        before = first[(row["policy"], row["seed"])]
        for name in COLUMNS[4:-1]:
            same = row[name] == before[name] or (math.isnan(row[name]) and math.isnan(before[name]))
            assert same, (row["policy"], name, row[name], before[name])


def test_thesis_verdicts_with_seeds() -> None:
    def table(hcs: list[float], bc: list[float], ppo: list[float]) -> Table:
        rows = [("HCS stan", "hcs", s) for s in hcs] + [("BC stan", "bc", s) for s in bc]
        rows += [("PPO", "ppo", s) for s in ppo]
        return Table(
            {
                "policy": [r[0] for r in rows],
                "kind": [r[1] for r in rows],
                "driver": ["" if r[1] == "ppo" else "stan" for r in rows],
                "seed": list(range(len(rows))),
                "sigma_stan": [r[2] for r in rows],
            }
        )

    (every,) = thesis_verdicts(table([0.5, 0.6], [0.2, 0.3], [0.01, math.nan]), ["stan"], {"stan": 0.7})
    assert every.outcome == "holds for every seed" and every.best_baseline == "BC stan"
    assert every.best_baseline_sigma == 0.3 and every.best_baseline_seed == 3  # the table's seed column
    assert every.hcs_mean == pytest.approx(0.55) and every.hcs_seeds == (0, 1)
    (means,) = thesis_verdicts(table([0.3, 0.6], [0.1, 0.35], [0.01, 0.02]), ["stan"], {})
    assert means.outcome == "holds on the seed means only (BC stan seed 3 is above an HCS seed)"
    (fails,) = thesis_verdicts(table([0.2, 0.25], [0.3, 0.35], [0.01, 0.02]), ["stan"], {})
    assert fails.outcome == "does not hold (BC stan's seed mean 0.325 >= HCS 0.225)"
    # the highest single seed and the highest seed mean may be different policies: both are named
    (split,) = thesis_verdicts(table([0.3, 0.31], [0.05, 0.4], [0.32, 0.33]), ["stan"], {})
    assert (split.best_baseline, split.best_baseline_sigma) == ("BC stan", 0.4)
    assert (split.closest_baseline, split.closest_baseline_mean) == ("PPO", pytest.approx(0.325))
    assert split.outcome.startswith("does not hold (PPO's seed mean 0.325")
    assert "highest baseline: BC stan seed 3 0.400; highest baseline seed mean: PPO 0.325" in split.line()
    (unscored,) = thesis_verdicts(table([math.nan], [0.1], [0.2]), ["stan"], {})
    assert unscored.outcome.startswith("does not hold (no scorable rollout")
    (alone,) = thesis_verdicts(table([0.4], [math.nan], [math.nan]), ["stan"], {})
    assert alone.outcome == "holds for every seed" and alone.best_baseline == ""
    assert "no baseline scorable" in alone.line()


def _pendulum_policy_dir(tmp_path: Path, template: Path) -> Path:
    """A policy directory whose file claims Pendulum-v1's observation space."""
    header, arrays = read_model_file(template / POLICY_FILE, POLICY_FORMAT, POLICY_FORMAT_VERSION)
    space = gym.make("Pendulum-v1").observation_space
    header["observation_space"] = {"shape": list(space.shape), "dtype": str(space.dtype)}
    arrays.update({"observation_space/low": space.low, "observation_space/high": space.high})
    directory = tmp_path / "pendulum"
    directory.mkdir()
    write_model_file(directory / POLICY_FILE, POLICY_FORMAT, POLICY_FORMAT_VERSION, header, arrays)
    return directory


def test_bad_input_is_refused_before_anything_is_trained(tiny_run: tuple[Path, str], tmp_path: Path) -> None:
    out, _ = tiny_run
    fresh = tmp_path / "fresh"
    damaged = tmp_path / "damaged.npz"
    damaged.write_bytes(b"PK not really")
    cases = [
        ({"rl_algos": ["ppo", "a2c"]}, "unknown RL algorithm 'a2c'"),
        ({"timesteps": 0}, "timesteps must be an integer >= 1, got 0"),
        ({"budget": "huge"}, "unknown budget 'huge'"),
        ({"n_roads": 0}, "the number of roads must be an integer >= 1"),
        ({"seeds": [0, 0]}, "seeds are repeated"),
        ({"rl_models": {"ppo": [out / "models/tiny/sac-200-seed0"]}}, "holds a SAC policy, given as PPO"),
        (
            {"rl_models": {"ppo": [_pendulum_policy_dir(tmp_path, out / "models/tiny/ppo-256-seed0")]}},
            "observation space",
        ),
        ({"rl_models": {"td3": [out / "models/tiny/sac-200-seed0"]}}, r"models given for \['td3'\]"),
        ({"hcs_models": [f"stan={damaged}"]}, r"damaged\.npz: not a readable HCS model file"),
        (
            {"hcs_models": [f"tim={out / 'models/tiny/hcs-stan-seed0.npz'}"]},
            "'tim' is not among the compared",
        ),
        ({"recordings_dir": tmp_path}, "no such recording dataset"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ValueError, match=message):
            compare(["stan"], **{"budget": "tiny", "out_dir": fresh, "progress": False, **kwargs})
    with pytest.raises(ValueError, match="unknown scripted driver 'bob'"):
        compare(["bob"], budget="tiny", out_dir=fresh, progress=False)
    assert not fresh.exists()  # nothing recorded, trained or written


def test_cli_reports_bad_input_with_exit_code_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["compare", "--budget", "tiny", "--rl-algos", "dqn", "--out", str(tmp_path / "x")])
    assert code == 2 and "hcs-gym compare: error: unknown RL algorithm 'dqn'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_budgets_refuse_budgets_of_zero() -> None:
    with pytest.raises(ValueError, match="ppo timesteps must be an integer >= 1, got 0"):
        dataclasses.replace(BUDGETS["tiny"], rl_timesteps={"ppo": 0})
    with pytest.raises(ValueError, match="budget n_roads must be an integer >= 1"):
        dataclasses.replace(BUDGETS["full"], n_roads=0)
    with pytest.raises(ValueError, match="timesteps must be an integer >= 1"):
        BUDGETS["full"].with_timesteps(-5)


def test_sigma_is_scored_where_the_similarity_study_drives_models(tmp_path: Path) -> None:
    """Every policy - an imitation model or RL - drives the roads, start speed and env of the held-out
    recordings (the study's model drives), with the budget's scoring options on top."""
    recordings = shipped_recordings_dir()
    references = load_driver_runs([recordings / f"{h}-train-v0" for h in ("stan", "tim")])
    held_out = load_driver_runs([recordings / f"{h}-test-v0" for h in ("stan", "tim")])
    for driver, kind in (("tim", "hcs"), ("", "ppo")):
        entry = Entry(kind, driver, 0, None, 0.0, 0, 0.02, "given")
        drives = similarity_drives(entry, references, held_out, {"time_limit_s": 60.0})
        runs = held_out[driver or "stan"]
        assert len(drives) == len(runs) == 3
        for drive, run in zip(drives, runs, strict=True):
            assert drive.reset_options == {**run.reset_options, "road": dict(run.road_spec)}
            assert drive.env_kwargs == {**run.env_kwargs, "time_limit_s": 60.0}
    full = BUDGETS["full"]  # the recipe's shipped demonstrations: nothing is recorded
    assert training_data("stan", full, ModelCache(tmp_path, "full"), False) == shipped_demonstrations("stan")
    assert not tmp_path.joinpath("demonstrations").exists()


def test_stale_cached_models_are_trained_again(tiny_run: tuple[Path, str], tmp_path: Path) -> None:
    """A cached model trained with other settings than the recipe / budget now asks for is not reused."""
    out = tmp_path / "stale"
    shutil.copytree(tiny_run[0], out)
    tiny, cache = BUDGETS["tiny"], ModelCache(out, "tiny")
    hcs = hcs_entry("stan", 0, tiny, cache, retrain=False, progress=False)
    assert hcs.origin == "cached"
    bigger = dataclasses.replace(tiny, hcs_hidden_units=2)
    retrained = hcs_entry("stan", 0, bigger, cache, retrain=False, progress=False)
    assert retrained.origin == "trained" and retrained.policy.max_hidden_units == 2
    assert hcs_entry("stan", 0, bigger, cache, retrain=False, progress=False).origin == "cached"
    longer = dataclasses.replace(bigger, bc_max_epochs=4)
    bc = bc_entry("stan", 0, retrained.policy, longer, cache, retrain=False, progress=False)
    assert bc.origin == "trained" and bc.policy.max_epochs == 4
    assert rl_entry("ppo", 0, tiny, cache, retrain=False, progress=False).origin == "cached"
    options = {"ppo": {**tiny.rl_options["ppo"], "n_envs": 2}}
    other = dataclasses.replace(tiny, rl_options={**tiny.rl_options, **options})
    assert rl_entry("ppo", 0, other, cache, retrain=False, progress=False).origin == "trained"
