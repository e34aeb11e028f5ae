"""Degenerate input to HCSDriving-v0 and its vector env: a clear error naming the argument, never a number."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import hcs_gym
from hcs_gym.checks import check_finite_number, check_real_array
from hcs_gym.env import HCSDrivingEnv
from hcs_gym.vector_env import HCSDrivingVectorEnv


@pytest.fixture(scope="module")
def env() -> HCSDrivingEnv:
    env = HCSDrivingEnv()
    env.reset(seed=0)
    env.step(np.array([0.01, 500.0]))
    return env


@pytest.mark.parametrize(
    ("action", "kind"),
    [
        (np.array([0.1 + 1j, 0.0]), "complex"),
        ([1j, 0.0], "complex"),
        (np.array([True, False]), "bool"),
        ([True, False], "bool"),
        (np.array([0.1, 0.0], dtype=object), "Python object"),
        (None, "Python object"),
        ({"delta": 0.1}, "Python object"),
        ("ab", "string"),
        (np.array(["0.1", "0"]), "string"),
        (b"ab", "bytes"),
    ],
)
def test_actions_not_of_real_numbers_raise_and_leave_the_car_unchanged(
    env: HCSDrivingEnv, action: object, kind: str
) -> None:
    before, steps = env.car_state, env.elapsed_steps
    with pytest.raises(
        ValueError, match=rf"^action must hold real numbers \(float or int\), got {kind} values"
    ):
        env.step(action)
    assert np.array_equal(env.car_state, before) and env.elapsed_steps == steps


@pytest.mark.parametrize(
    "action", [np.zeros(3), np.zeros((2, 1)), np.zeros((1, 2)), 0.1, [[0.0, 1.0], [2.0]]]
)
def test_actions_of_the_wrong_shape_raise(env: HCSDrivingEnv, action: object) -> None:
    with pytest.raises(
        ValueError, match=r"^action must (have|be an array of) shape \(2,\) = \[delta_rad, P_f_N\]"
    ):
        env.step(action)


def test_int_and_float_actions_are_cast_to_float32_as_before() -> None:
    observations = []
    for action in (
        np.array([0, 1000]),
        np.array([0.0, 1000.0], np.float32),
        [0.0, 1000.0],
        np.array([0, 1000], np.uint16),
    ):
        env = HCSDrivingEnv()
        env.reset(seed=4)
        observations.append(env.step(action)[0])
    assert all(np.array_equal(obs, observations[0]) for obs in observations)


def test_an_action_beyond_float32_says_so(env: HCSDrivingEnv) -> None:
    with (
        pytest.warns(RuntimeWarning, match="overflow"),
        pytest.raises(ValueError, match=r"not finite.*float32"),
    ):
        env.step(np.array([1e300, 0.0]))


def test_step_and_render_before_the_first_reset_ask_for_reset() -> None:
    assert isinstance(gym.make(hcs_gym.ENV_ID), gym.wrappers.OrderEnforcing)
    with pytest.raises(ResetNeeded, match=r"call reset\(\) before step\(\)"):
        HCSDrivingEnv().step(np.zeros(2))
    with pytest.raises(ResetNeeded, match=r"call reset\(\) before render\(\)"):
        HCSDrivingEnv(render_mode="rgb_array").render()
    venv = HCSDrivingVectorEnv(3)
    with pytest.raises(ResetNeeded, match=r"call reset\(\) before step\(\) \(cars \[0, 1, 2\]"):
        venv.step(np.zeros((3, 2)))
    venv.reset(seed=0, options={"reset_mask": np.array([True, False, True])})
    with pytest.raises(ResetNeeded, match=r"cars \[1\] have never been reset"):
        venv.step(np.zeros((3, 2)))
    venv.reset(options={"reset_mask": np.array([False, True, False])})
    assert venv.step(np.zeros((3, 2)))[0].shape == (3, 35)


@pytest.mark.parametrize("options", [[1, 2], "road", (("speed_mps", 1.0),), 5])
def test_reset_options_must_be_a_dict(env: HCSDrivingEnv, options: object) -> None:
    with pytest.raises(ValueError, match=r"^reset options must be a dict or None, got "):
        env.reset(options=options)
    with pytest.raises(ValueError, match=r"^reset options must be a dict or None, got "):
        HCSDrivingVectorEnv(2).reset(options=options)


def test_unknown_reset_options_list_the_known_ones(env: HCSDrivingEnv) -> None:
    with pytest.raises(
        ValueError, match=r"unknown reset option\(s\) \['a', 1\]; allowed: \['road', 'speed_mps'\]$"
    ):
        env.reset(options={1: 2, "a": 3})
    with pytest.raises(ValueError, match=r"allowed: \['road', 'speed_mps', 'reset_mask'\]$"):
        HCSDrivingVectorEnv(2).reset(options={"weather": "rain"})
    assert env.reset(options={"speed_mps": 7, "road": "random"})[0][1] == 7.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speed_mps": True}, r"^speed_mps must be a finite real number >= 0, got True"),
        ({"speed_mps": "20"}, r"^speed_mps must be a finite real number >= 0, got '20'"),
        ({"speed_mps": np.array([20.0])}, r"^speed_mps must be a finite real number"),
        ({"time_limit_s": True}, r"^time_limit_s must be a finite real number, got True"),
        ({"time_limit_s": "300"}, r"^time_limit_s must be a finite real number, got '300'"),
        ({"time_limit_s": None}, r"^time_limit_s must be a finite real number, got None"),
        ({"time_limit_s": 1e-9}, r"^time_limit_s must be .*at least one physics step of 0.02 s"),
        ({"lateral_penalty_mps": True}, r"^lateral_penalty_mps must be a finite real number >= 0, got True"),
        ({"lateral_penalty_mps": "5"}, r"^lateral_penalty_mps must be a finite real number >= 0"),
        ({"lateral_penalty_mps": 1j}, r"^lateral_penalty_mps must be a finite real number >= 0"),
        ({"action_repeat": 10**30}, r"^action_repeat must be <= the time limit's 15000 physics steps"),
        (
            {"action_repeat": 11, "time_limit_s": 0.2},
            r"^action_repeat must be <= the time limit's 10 physics",
        ),
        ({"vehicle": True}, r"^vehicle must be None, a VehicleParams or a dict"),
        ({"vehicle": {"warp": 1}}, r"^vehicle has unknown key\(s\) \['warp'\]; known: \['mass_kg', "),
        ({"random_road": "x"}, r"^random_road must be None, a RandomRoadConfig or a dict"),
        (
            {"random_road": {"nope": 1}},
            r"^random_road has unknown key\(s\) \['nope'\]; known: \['length_m', ",
        ),
    ],
)
def test_bad_constructor_arguments_name_themselves(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        HCSDrivingEnv(**kwargs)
    with pytest.raises(ValueError, match=message):
        HCSDrivingVectorEnv(2, **kwargs)


@pytest.mark.parametrize(
    ("speed", "message"),
    [
        (True, "got True"),
        ("20", "got '20'"),
        (None, "got None"),
        (float("nan"), "got nan"),
        (float("inf"), "got inf"),
        (-1.0, "got -1.0"),
    ],
)
def test_bad_reset_speeds_raise(env: HCSDrivingEnv, speed: object, message: str) -> None:
    with pytest.raises(
        ValueError, match=rf"^options\['speed_mps'\] must be a finite real number >= 0, {message}"
    ):
        env.reset(options={"speed_mps": speed})


def test_seeds_are_integers_at_least_zero(env: HCSDrivingEnv) -> None:
    for seed in (True, -1, "1", 1.5):
        with pytest.raises(ValueError, match=r"^seed must be an integer in \[0, 2\*\*63\)"):
            env.reset(seed=seed)
    assert np.array_equal(env.reset(seed=np.int64(3))[0], env.reset(seed=3)[0])
    venv = HCSDrivingVectorEnv(2)
    for seed, message in (
        (True, "seed must be None"),
        (1.5, "seed must be None"),
        ("ab", "seed must be None"),
        ([0, True], r"seed\[1\] must be an integer in \[0, 2\*\*63\)"),
        ([0, -1], r"seed\[1\]"),
    ):
        with pytest.raises(ValueError, match=f"^{message}"):
            venv.reset(seed=seed)
    assert np.array_equal(venv.reset(seed=np.int64(5))[0], venv.reset(seed=[5, 6])[0])


@pytest.mark.parametrize(
    ("actions", "message"),
    [
        (np.zeros((2, 2), complex), "must hold real numbers .* got complex"),
        (np.zeros((2, 2), bool), "must hold real numbers .* got bool"),
        (np.full((2, 2), "a"), "must hold real numbers .* got string"),
        (np.zeros((3, 2)), r"must have shape \(2, 2\) = \[delta_rad, P_f_N\] per car, got shape \(3, 2\)"),
        (np.zeros(2), r"must have shape \(2, 2\)"),
    ],
)
def test_vector_env_actions_must_be_real_numbers_of_shape_n_2(actions: np.ndarray, message: str) -> None:
    venv = HCSDrivingVectorEnv(2)
    venv.reset(seed=0)
    before = venv.car_states
    with pytest.raises(ValueError, match=f"^actions {message}"):
        venv.step(actions)
    assert np.array_equal(venv.car_states, before)
    assert venv.step(np.array([[0, 100], [0, 200]]))[0].shape == (2, 35), "int actions are cast"


def test_vector_env_car_index_and_reset_mask_name_what_was_given() -> None:
    venv = HCSDrivingVectorEnv(2)
    venv.reset(seed=0)
    for index in (True, 1.7, "a"):
        with pytest.raises(ValueError, match=rf"^car index must be an integer in \[0, 2\), got {index!r}"):
            venv.road(index)
    assert venv.road(np.int64(1)) == venv.road(1)
    with pytest.raises(
        ValueError, match=r"reset_mask'\] must be a bool numpy array of shape \(2,\), got \[True"
    ):
        venv.reset(options={"reset_mask": [True, False]})


def test_check_helpers() -> None:
    assert check_finite_number(np.float32(2.5), "x", 0.0, 3.0) == 2.5 and check_finite_number(3, "x") == 3.0
    for value, bounds, message in (
        (10**400, (None, None), "x must be a finite real number, got 1000"),
        (np.bool_(True), (None, None), "x must be a finite real number, got "),
        (4.0, (0.0, 3.0), r"x must be a finite real number in \[0, 3\], got 4.0"),
        (-1, (0.0, None), "x must be a finite real number >= 0, got -1"),
        (2, (None, 1.0), "x must be a finite real number <= 1, got 2"),
    ):
        with pytest.raises(ValueError, match=f"^{message}"):
            check_finite_number(value, "x", *bounds)
    a = np.zeros(2, np.float32)
    assert check_real_array(a, (2,), "a") is a
