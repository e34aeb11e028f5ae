"""HCSDriving-v0 (hcs_gym.env): API conformance, determinism, bad input, episode ends, rewards."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import hcs_gym
from agents.scripted import LaneKeepingDriver
from hcs_gym.env import HCSDrivingEnv
from hcs_gym.layout import (
    COMMAND_SLICE,
    DT_S,
    FORCE_MAX_N,
    OBS_SIZE,
    PREVIEW_X_SLICE,
    PREVIEW_Y_SLICE,
    STATE_SLICE,
    STEER_LIMIT_RAD,
)
from hcs_gym.road import Road, episode_seed, random_road, s_curve

INFO_KEYS = {
    "pose", "arc_length_m", "lateral_offset_m", "heading_error_rad", "speed_mps", "lat_accel_mps2",
    "lon_accel_mps2", "energy_J", "action_clipped", "road_length_m",
}  # fmt: skip


def drive(env: gym.Env, actions: np.ndarray, seed: int | None = 0, options: dict | None = None) -> dict:
    """Reset, then apply the actions until the episode ends; everything the env returned."""
    obs, info = env.reset(seed=seed, options=options)
    out = {"obs": [obs], "reward": [], "info": [info], "end": None}
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        out["obs"].append(obs)
        out["reward"].append(reward)
        out["info"].append(info)
        if terminated or truncated:
            out["end"] = info["end_reason"]
            break
    return out


def driver_actions(env: gym.Env, seed: int, steps: int, options: dict | None = None) -> np.ndarray:
    driver = LaneKeepingDriver()
    obs, _ = env.reset(seed=seed, options=options)
    actions = []
    for _ in range(steps):
        action = driver.predict(obs)[0]
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    return np.array(actions)


def test_gymnasium_and_sb3_env_checkers_pass() -> None:
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*symmetric and normalized.*")  # physical units, by design
        check_env(HCSDrivingEnv(), skip_render_check=True)
        sb3_check_env(HCSDrivingEnv())


def test_registered_with_string_entry_points_and_usable_in_a_fresh_process() -> None:
    spec = gym.spec(hcs_gym.ENV_ID)
    assert spec.entry_point == "hcs_gym.env:HCSDrivingEnv"
    assert spec.vector_entry_point == "hcs_gym.vector_env:HCSDrivingVectorEnv"
    code = (
        "import sys, gymnasium as gym, numpy as np\n"
        "env = gym.make('hcs_gym:HCSDriving-v0')\n"
        "obs, info = env.reset(seed=0)\n"
        "env.step(np.array([0.0, 100.0]))\n"
        "assert obs.shape == (35,)\n"
        "print('pygame' in sys.modules)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True
    )
    assert result.stdout.strip() == "False", "render_mode=None must never import pygame"


def test_observation_layout_at_reset() -> None:
    env = gym.make(hcs_gym.ENV_ID, speed_mps=17.0)
    obs, info = env.reset(seed=4)
    road = env.unwrapped.road
    assert obs.dtype == np.float32 and obs.shape == (OBS_SIZE,)
    assert obs[STATE_SLICE].tolist() == [0.0, 17.0, 0.0] and obs[COMMAND_SLICE].tolist() == [0.0, 0.0]
    expected = road.preview_points(np.array([*road.start_pose]))[0]
    assert np.allclose(obs[PREVIEW_X_SLICE], expected[:, 0], atol=1e-4)
    assert np.allclose(obs[PREVIEW_Y_SLICE], expected[:, 1], atol=1e-4)
    assert set(info) == INFO_KEYS and info["pose"].shape == (3,) and info["speed_mps"] == 17.0
    assert info["road_length_m"] == road.length_m == 2000.0


def test_same_seed_same_trajectory_and_seeds_differ() -> None:
    rng = np.random.default_rng(0)
    actions = rng.uniform([-0.03, -3000.0], [0.03, 3000.0], (300, 2)).astype(np.float32)
    runs = [drive(gym.make(hcs_gym.ENV_ID), actions, seed=seed) for seed in (5, 5, 6)]
    assert np.array_equal(np.array(runs[0]["obs"]), np.array(runs[1]["obs"]))
    assert runs[0]["reward"] == runs[1]["reward"]
    assert not np.array_equal(runs[0]["obs"][0], runs[2]["obs"][0]), "another seed, another road"


def test_float32_actions_replay_bit_identically() -> None:
    env = gym.make(hcs_gym.ENV_ID)
    actions = driver_actions(env, seed=3, steps=1500)
    assert actions.dtype == np.float32
    stored = json.loads(json.dumps(actions.tolist()))  # as a recorder would keep them
    first = drive(gym.make(hcs_gym.ENV_ID), actions, seed=3)
    replay = drive(gym.make(hcs_gym.ENV_ID), np.array(stored, dtype=np.float32), seed=3)
    as_float64 = drive(gym.make(hcs_gym.ENV_ID), actions.astype(np.float64), seed=3)
    assert np.array_equal(np.array(first["obs"]), np.array(replay["obs"]))
    assert np.array_equal(np.array(first["obs"]), np.array(as_float64["obs"]))
    assert [i["pose"].tolist() for i in first["info"]] == [i["pose"].tolist() for i in replay["info"]]


def test_episode_metadata_rebuilds_the_episode() -> None:
    env = gym.make(hcs_gym.ENV_ID)
    env.reset(seed=8)
    obs, _ = env.reset()  # the second episode of seed 8
    meta = json.loads(json.dumps(env.unwrapped.episode_metadata))
    assert meta["reset_seed"] == 8 and meta["episode_index"] == 1 and meta["env_id"] == hcs_gym.ENV_ID
    assert meta["road_seed"] == episode_seed(meta["reset_key"], 1)
    assert Road.from_spec(meta["road"]) == env.unwrapped.road == random_road(meta["road_seed"])
    assert meta["initial_state"] == [*env.unwrapped.road.start_pose.tolist(), 0.0, 20.0, 0.0]
    assert env.unwrapped.car_state.tolist() == meta["initial_state"]
    driver = LaneKeepingDriver()
    actions, observed = [], [obs]
    for _ in range(400):
        actions.append(driver.predict(observed[-1])[0])
        observed.append(env.step(actions[-1])[0])
    rebuilt = gym.make(hcs_gym.ENV_ID, road=meta["road"], speed_mps=meta["start_speed_mps"])
    replay = drive(rebuilt, np.array(actions), seed=None)
    assert np.array_equal(np.array(replay["obs"]), np.array(observed))


def test_reset_options_choose_road_and_speed() -> None:
    env = gym.make(hcs_gym.ENV_ID)
    curve = s_curve(45.0)
    obs, info = env.reset(seed=0, options={"road": curve, "speed_mps": 12.5})
    assert env.unwrapped.road is curve and obs[1] == 12.5 and info["road_length_m"] == curve.length_m
    env.reset(options={"road": {"generator": "s_curve", "radius_m": 45.0}})
    assert env.unwrapped.road == curve
    env.reset(options={"road": curve.spec})
    assert env.unwrapped.road == curve
    _, info = env.reset()
    assert info["road_length_m"] == 2000.0, "without options the default random road returns"


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"speed_mps": -1.0}, "speed_mps"),
        ({"speed_mps": float("nan")}, "speed_mps"),
        ({"speed_mps": 500.0}, "top speed"),
        ({"road": "motorway"}, "unknown road kind"),
        ({"road": Road([60.0], [0.0], 8.0)}, "shorter than the 100 m preview"),
        ({"road": {"generator": "s_curve"}}, "radius_m"),
        ({"weather": "rain"}, "unknown reset option"),
    ],
)
def test_invalid_reset_options_raise(options: dict, message: str) -> None:
    env = gym.make(hcs_gym.ENV_ID)
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options=options)


def test_invalid_constructor_arguments_raise() -> None:
    for kwargs, message in (
        ({"action_repeat": 0}, "action_repeat"),
        ({"time_limit_s": -5.0}, "time_limit_s"),
        ({"speed_mps": -2.0}, "speed_mps"),
        ({"random_road": {"length_m": 50.0}}, "length_m"),
        ({"render_mode": "ascii"}, "render_mode"),
    ):
        with pytest.raises(ValueError, match=message):
            HCSDrivingEnv(**kwargs)


def test_bad_actions_raise_and_leave_the_car_unchanged() -> None:
    env = gym.make(hcs_gym.ENV_ID)
    env.reset(seed=1)
    env.step(np.array([0.01, 500.0]))
    before = env.unwrapped.car_state
    steps = env.unwrapped.elapsed_steps
    for bad, message in (
        (np.array([np.nan, 0.0]), "not finite"),
        (np.array([0.0, np.inf]), "not finite"),
        (np.zeros(3), "shape"),
        (np.zeros((1, 2)), "shape"),
        (0.1, "shape"),
    ):
        with pytest.raises(ValueError, match=message) as err:
            env.step(bad)
        assert "action" in str(err.value)
        assert np.array_equal(env.unwrapped.car_state, before) and env.unwrapped.elapsed_steps == steps
    reference = gym.make(hcs_gym.ENV_ID)
    reference.reset(seed=1)
    reference.step(np.array([0.01, 500.0]))
    assert np.array_equal(env.step(np.array([0.0, 0.0]))[0], reference.step(np.array([0.0, 0.0]))[0])


def test_out_of_range_actions_are_clipped_and_flagged() -> None:
    env = gym.make(hcs_gym.ENV_ID)
    env.reset(seed=2)
    obs, _, _, _, info = env.step(np.array([0.5, 9000.0]))
    assert info["action_clipped"] is True
    assert obs[COMMAND_SLICE].tolist() == [np.float32(STEER_LIMIT_RAD), np.float32(FORCE_MAX_N)]
    obs, _, _, _, info = env.step(np.array([np.float32(STEER_LIMIT_RAD), -8000.0], dtype=np.float32))
    assert info["action_clipped"] is False, "the float32 limit itself is in range"
    clipped = gym.make(hcs_gym.ENV_ID)
    clipped.reset(seed=2)
    clipped.step(np.array([0.2, 4000.0]))
    assert np.array_equal(clipped.step(np.array([0.2, -8000.0]))[0], obs)


def test_every_end_reason() -> None:
    env = gym.make(hcs_gym.ENV_ID)
    off = drive(env, np.tile([0.2, 0.0], (500, 1)), seed=0)
    assert off["end"] == "off_road" and abs(off["info"][-1]["lateral_offset_m"]) > 4.0
    assert all("end_reason" not in i for i in off["info"][:-1])

    curve = s_curve(60.0)
    done = drive(env, driver_actions(env, 0, 3000, {"road": curve}), seed=0, options={"road": curve})
    assert done["end"] == "road_end" and done["info"][-1]["arc_length_m"] >= curve.length_m

    short = gym.make(hcs_gym.ENV_ID, time_limit_s=1.0)
    timed = drive(short, np.tile([0.0, 300.0], (100, 1)), seed=0)
    assert timed["end"] == "time_limit" and len(timed["reward"]) == round(1.0 / DT_S)

    wide = Road([400.0], [0.0], 120.0)  # room to turn around without leaving the road
    spun = drive(env, np.tile([0.2, 300.0], (2000, 1)), seed=0, options={"road": wide, "speed_mps": 6.0})
    assert spun["end"] == "spin_out" and abs(spun["info"][-1]["heading_error_rad"]) > math.pi / 2


def test_terminated_and_truncated_flags_follow_the_end_reason() -> None:
    env = gym.make(hcs_gym.ENV_ID, time_limit_s=0.5)
    env.reset(seed=0)
    for _ in range(25):
        _, _, terminated, truncated, info = env.step(np.array([0.0, 200.0]))
    assert truncated and not terminated and info["end_reason"] == "time_limit"
    env = gym.make(hcs_gym.ENV_ID)
    env.reset(seed=0)
    while True:
        _, _, terminated, truncated, info = env.step(np.array([-0.2, 200.0]))
        if terminated or truncated:
            break
    assert terminated and not truncated and info["end_reason"] == "off_road"


def test_reward_is_progress_minus_lateral_penalty() -> None:
    env = gym.make(hcs_gym.ENV_ID, lateral_penalty_mps=5.0)
    curve = s_curve(50.0)
    actions = driver_actions(env, 0, 3000, {"road": curve})
    run = drive(env, actions, seed=0, options={"road": curve})
    arc = np.array([i["arc_length_m"] for i in run["info"]])
    offset = np.array([i["lateral_offset_m"] for i in run["info"]])
    progress = np.diff(np.minimum(arc, curve.length_m))
    penalty = 5.0 * (offset[1:] / 4.0) ** 2 * DT_S
    assert np.allclose(run["reward"], progress - penalty, atol=1e-9)
    assert sum(run["reward"]) == pytest.approx(curve.length_m - penalty.sum())
    circling = gym.make(hcs_gym.ENV_ID, road=Road([400.0], [0.0], 120.0), speed_mps=6.0)
    ring = drive(circling, np.tile([0.2, 300.0], (2000, 1)), seed=0)
    assert sum(ring["reward"]) < 30.0, "speed alone is not rewarded"


def test_action_repeat_equals_repeated_steps() -> None:
    actions = np.tile(np.array([0.01, 800.0], dtype=np.float32), (40, 1))
    fine = drive(gym.make(hcs_gym.ENV_ID), actions, seed=3)
    coarse = drive(gym.make(hcs_gym.ENV_ID, action_repeat=4), actions[:10], seed=3)
    assert np.array_equal(np.array(coarse["obs"]), np.array(fine["obs"])[::4])
    assert np.allclose(coarse["reward"], np.add.reduceat(fine["reward"], np.arange(0, 40, 4)), rtol=1e-12)
    assert gym.make(hcs_gym.ENV_ID, action_repeat=5).metadata["render_fps"] == 10.0


def test_driver_completes_random_roads_with_plausible_physics() -> None:
    env = gym.make(hcs_gym.ENV_ID)
    for seed in (0, 1):
        run = drive(env, driver_actions(env, seed, 6000), seed=seed)
        assert run["end"] == "road_end"
        info = run["info"]
        assert max(abs(i["lateral_offset_m"]) for i in info) < 2.0
        assert max(abs(i["lat_accel_mps2"]) for i in info) <= 1.05 * 9.81
        energy = [i["energy_J"] for i in info]
        assert np.all(np.diff(energy) >= 0.0) and energy[-1] > 0.0


def test_rgb_array_rendering_returns_frames() -> None:
    env = gym.make(hcs_gym.ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([0.0, 500.0]))
    frame = env.render()
    assert (
        isinstance(frame, np.ndarray) and frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    )
    env.reset(seed=1)
    assert env.render().shape == frame.shape
    env.close()


def _module_constants() -> dict[str, set[str]]:
    """Top-level names each loaded hcs_gym module assigns itself (not imports): where constants live."""
    import ast
    from pathlib import Path

    defined: dict[str, set[str]] = {}
    for name, module in list(sys.modules.items()):
        if not name.startswith("hcs_gym") or getattr(module, "__file__", None) is None:
            continue
        names: set[str] = set()
        for node in ast.parse(Path(module.__file__).read_text()).body:
            targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
            for target in targets:
                for leaf in ast.walk(target) if target is not None else ():
                    if isinstance(leaf, ast.Name):
                        names.add(leaf.id)
        defined[name] = names
    return defined


def _reached_modules(dispatcher: object, defined: dict[str, set[str]]) -> set[str]:
    """Modules whose compiled functions or constants a kernel uses, through the kernels it calls too."""
    import types

    import numba

    reached: set[str] = set()
    pending, seen = [dispatcher], set()
    while pending:
        func = pending.pop().py_func
        if func in seen:
            continue
        seen.add(func)
        codes, names = [func.__code__], set()
        while codes:
            code = codes.pop()
            names |= set(code.co_names)
            codes += [c for c in code.co_consts if isinstance(c, types.CodeType)]
        for name in names & set(func.__globals__):
            value = func.__globals__[name]
            if isinstance(value, numba.core.registry.CPUDispatcher):
                reached.add(value.py_func.__module__)
                pending.append(value)
            elif isinstance(value, (int, float, np.number)):
                reached |= {module for module, names in defined.items() if name in names}
    return reached


def test_kernel_cache_fingerprints_cover_every_module_the_kernels_use() -> None:
    """numba's cache watches only a kernel's own file: a cached kernel that uses another module's compiled
    functions or constants is built with its module's fingerprint in its closure, and that fingerprint
    covers every such module (hcs_gym.kernel_cache); the env's step and reset drivers above all."""
    import numba

    import hcs_gym.vector_env  # noqa: F401  (loads every kernel of the env)
    from hcs_gym.kernel_cache import kernel_dependencies, sources_fingerprint
    from hcs_gym.simulation import kernels

    defined = _module_constants()
    checked = []
    for module_name in sorted(defined):
        module = sys.modules[module_name]
        for value in vars(module).values():
            if not isinstance(value, numba.core.registry.CPUDispatcher):
                continue
            if value.py_func.__module__ != module_name:
                continue
            others = _reached_modules(value, defined) - {module_name}
            assert others <= set(kernel_dependencies(module_name)), (value, others)
            if others and value.targetoptions.get("inline") != "always":
                captured = [cell.cell_contents for cell in value.py_func.__closure__ or ()]
                flat = [c for item in captured for c in (item if isinstance(item, tuple) else (item,))]
                assert sources_fingerprint(module_name) in flat, value
                checked.append(value.py_func.__name__)
    assert {"step_cars", "reset_cars", "build_table", "generate_random_rows", "project_many"} <= set(checked)
    driver_modules = _reached_modules(kernels.step_cars_serial, defined)
    used = {"hcs_gym.dynamics", "hcs_gym.road.projection", "hcs_gym.road.random_rows", "hcs_gym.hashing"}
    assert used | {"hcs_gym.layout", "hcs_gym.road.table", "hcs_gym.simulation.columns"} <= driver_modules
