"""A driver's delay and deadband read off its recordings (agents.imitation.estimation)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents.compare.recipes import (
    DEMONSTRATION_PERTURBATION,
    hand_representation,
    preset_delay,
    shipped_demonstrations,
)
from agents.imitation.demonstrations import steer_deadband
from agents.imitation.estimation import FALLBACK_DELAY_STEPS, estimate_deadband, estimate_delay, hold_steps
from agents.scripted import PRESETS
from agents.test_drivers import TEST_DRIVERS, make_test_driver
from agents.tuning_drivers import TUNING_DRIVERS, make_tuning_driver
from hcs_gym.dynamics import DEFAULT_VEHICLE
from hcs_gym.layout import (
    N_PREVIEW,
    OBS_SIZE,
    OBS_V_ETA,
    OBS_V_XI,
    PREVIEW_SPACING_M,
    PREVIEW_X_SLICE,
    PREVIEW_Y_SLICE,
    STEER_LIMIT_RAD,
)
from hcs_gym.recording import DriverInfo, record


@dataclass
class Arrays:
    """An episode as bare arrays (what the estimators read)."""

    observations: np.ndarray
    commands: np.ndarray
    intended_commands: np.ndarray | None = None


def pulses(n_steps: int, seed: int, hold: int = 50) -> np.ndarray:
    """(n_steps,) held steering pulses on half the windows, 0.01 rad."""
    rng = np.random.default_rng(seed)
    windows = rng.normal(0.0, 0.01, n_steps // hold + 1) * (rng.random(n_steps // hold + 1) < 0.5)
    return np.repeat(windows, hold)[:n_steps]


def arrays(
    steer: np.ndarray, applied_steer: np.ndarray | None = None, force: np.ndarray | None = None
) -> Arrays:
    force = np.full(steer.size, 500.0) if force is None else force
    intended = np.column_stack([steer, force])
    applied = intended if applied_steer is None else np.column_stack([applied_steer, force])
    observations = np.zeros((steer.size + 1, OBS_SIZE), np.float32)
    return Arrays(observations, applied, None if applied_steer is None else intended)


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_delay_is_read_off_its_shipped_recordings(name: str) -> None:
    estimate = estimate_delay(shipped_demonstrations(name))
    assert abs(estimate.steps - PRESETS[name].delay_steps) <= 1, estimate
    assert estimate.method == "perturbation response" and estimate.warning is None
    assert estimate.uncertainty_steps > 0.0 and estimate.peak_quality >= 4.0
    assert estimate.hold_steps == PRESETS[name].tau_steps  # the commonest run of unchanged commands


def test_the_recipe_uses_the_estimate_once_per_dataset() -> None:
    first = preset_delay("oliver")
    assert preset_delay("oliver") is first  # cached
    assert hand_representation("oliver").delay == first.steps


def test_a_decision_clock_is_found_only_on_regular_holds() -> None:
    held = np.repeat(np.arange(40.0) * 0.01, 5)  # a new value every 5 steps, from step 0
    assert hold_steps([arrays(np.r_[np.zeros(3), held])]) == (5, True, 3)
    ramp = np.r_[np.zeros(20), np.arange(1, 11) * 0.01, np.full(7, 0.1), np.arange(9, -1, -1) * 0.01]
    assert hold_steps([arrays(ramp)])[:2] == (1, False)


def test_white_noise_steering_gives_the_fallback_with_a_warning() -> None:
    rng = np.random.default_rng(0)
    n = 6000
    steer = rng.normal(0.0, 0.01, n)  # answers nothing
    episode = arrays(steer, steer + pulses(n, 1))
    with pytest.warns(UserWarning, match="no clear delay.*using delay 0"):
        estimate = estimate_delay([episode])
    assert estimate.steps == FALLBACK_DELAY_STEPS and estimate.method == "fallback"
    assert estimate.warning is not None and "record perturbed runs" in estimate.warning
    with pytest.warns(UserWarning, match="no clear delay"):  # unperturbed runs cannot pin it
        assert estimate_delay([arrays(steer)]).method == "fallback"


def test_a_delayed_answer_to_pulses_is_found() -> None:
    """Intended steering that answers each pulse edge 9 steps after it is first seen: delay 9."""
    rng = np.random.default_rng(2)
    n, delay = 8000, 9
    pulse = pulses(n, 3)
    edges = np.diff(pulse, prepend=0.0)
    answer = np.convolve(edges, -0.3 * np.exp(-np.arange(30) / 8.0))[:n]
    change = np.r_[np.zeros(delay + 1), answer[: n - delay - 1]] + rng.normal(0.0, 1e-4, n)
    steer = np.cumsum(change)
    estimate = estimate_delay([arrays(steer, steer + pulse)])
    assert estimate.steps == delay and estimate.method == "perturbation response"


def test_a_test_driver_delay_is_recovered(tmp_path: Path) -> None:
    """The two-point driver (true delay 10) on two perturbed 600 m runs reads 11 +/- 0.5. With its
    first, relay-like gains (full lock half the time) it read 14 +/- 4.5 and this test was an expected
    failure."""
    driver = make_test_driver("two_point", seed=1)
    runs = record(
        driver,
        DriverInfo.of(driver, "two_point", "scripted"),
        tmp_path / "two-point",
        n_episodes=2,
        road_seed=300,
        road_length_m=600.0,
        perturbation=DEMONSTRATION_PERTURBATION,
        progress=False,
    )
    assert abs(estimate_delay(runs).steps - driver.delay_steps) <= 1


def test_a_slowly_growing_answer_is_extrapolated_back_to_its_onset() -> None:
    """An answer that grows as a ramp from 7 steps after a pulse is seen (a driver steering on where
    the road lies ahead): its first strong lag comes late, its extrapolated onset does not."""
    rng = np.random.default_rng(7)
    n, delay = 12000, 6
    pulse = pulses(n, 8)
    edges = np.diff(pulse, prepend=0.0)
    answer = np.convolve(edges, -0.002 * np.minimum(np.arange(40), 12.0))[:n]
    change = np.r_[np.zeros(delay + 1), answer[: n - delay - 1]] + rng.normal(0.0, 2e-4, n)
    steer = np.cumsum(change)
    estimate = estimate_delay([arrays(steer, steer + pulse)])
    assert abs(estimate.steps - delay) <= 1 and estimate.uncertainty_steps >= 0.5


def test_steering_clipped_at_the_limit_is_no_pulse() -> None:
    """Where the applied steering is clipped, applied - intended follows the driver, not the pulses."""
    rng = np.random.default_rng(9)
    n = 8000
    steer = 0.19 + rng.normal(0.0, 0.01, n)  # answers nothing, often beyond the limit
    applied = np.clip(steer + pulses(n, 10), -STEER_LIMIT_RAD, STEER_LIMIT_RAD)
    with pytest.warns(UserWarning, match="no clear delay"):
        assert estimate_delay([arrays(steer, applied)]).method == "fallback"


def test_tuning_drivers_are_batched_like_single_cars_and_drive_their_delay() -> None:
    rng = np.random.default_rng(11)
    obs = rng.normal(0.0, 1.0, (2, OBS_SIZE)).astype(np.float32)
    obs[:, 1] = 20.0
    obs[:, 5:20] = np.arange(1, 16) * 100.0 / 15.0
    for name in TUNING_DRIVERS:
        driver = make_tuning_driver(name, seed=5)
        batch, _ = driver.predict(obs)
        single = [driver.predict(o)[0] for o in obs]
        np.testing.assert_array_equal(batch, np.stack(single))
        np.testing.assert_array_equal(batch, obs[:, 3:5])  # nothing perceived yet
        assert driver.params["delay_steps"] == TUNING_DRIVERS[name][1]["delay_steps"]
    with pytest.raises(ValueError, match="unknown tuning driver"):
        make_tuning_driver("nobody")


def test_test_drivers_are_batched_like_single_cars_and_hold_until_they_perceive() -> None:
    rng = np.random.default_rng(4)
    obs = rng.normal(0.0, 1.0, (2, OBS_SIZE)).astype(np.float32)
    obs[:, 1] = 20.0
    obs[:, 5:20] = np.arange(1, 16) * 100.0 / 15.0  # preview points ahead
    for name in TEST_DRIVERS:
        driver = make_test_driver(name, seed=5)
        batch, _ = driver.predict(obs)
        single = [driver.predict(o)[0] for o in obs]
        np.testing.assert_array_equal(batch, np.stack(single))
        if driver.delay_steps > 0:  # nothing perceived yet: the start command is held
            np.testing.assert_array_equal(batch, obs[:, 3:5])
    with pytest.raises(ValueError, match="unknown test driver"):
        make_test_driver("nobody")
    with pytest.raises(ValueError, match="delay_steps"):
        make_test_driver("two_point", delay_steps=-1)


def test_the_deadband_of_oliver_and_stan_and_not_of_a_keyboard_ramp() -> None:
    assert 0.012 <= estimate_deadband(shipped_demonstrations("oliver")) <= 0.0123
    assert estimate_deadband(shipped_demonstrations("stan")) == 0.0
    # a key held: the steering ramps 0.01 rad a step, re-centres 0.02 a step, rests at 0 in between
    taps = []
    for length in (3, 8, 5, 12, 6) * 6:
        up = np.arange(1, length + 1) * 0.01
        down = np.maximum(up[-1] - np.arange(1, length // 2 + 2) * 0.02, 0.0)
        taps.append(np.r_[np.zeros(15), up, down])
    steer = np.concatenate(taps)
    pedal = 500.0 + np.random.default_rng(6).normal(0.0, 50.0, steer.size)  # a decision every step
    ramp = arrays(steer, force=pedal)
    assert np.mean(np.diff(steer) == 0.0) > 0.1  # the old rule's held share is met
    assert steer_deadband([ramp]) == 0.0


def test_the_banded_driver_steers_in_notches_and_pedals_in_levels() -> None:
    driver = make_test_driver("banded", seed=2, force_noise_n=0.0)
    env = gym.make("HCSDriving-v0")
    obs, _ = env.reset(seed=0)
    state, commands = None, []
    for _ in range(400):
        action, state = driver.predict(obs, state)
        commands.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    steer, force = np.asarray(commands, dtype=np.float64)[driver.delay_steps :].T
    notches = steer / driver.notch_rad
    np.testing.assert_allclose(notches, np.round(notches), atol=1e-4)  # float32 actions
    assert set(np.round(force, 1)) <= set(driver.PEDAL_LEVELS_N)
    assert len(set(np.round(notches))) > 2 and len(set(np.round(force, 1))) > 1  # it does steer and pedal


def test_the_preview_driver_wants_the_arc_it_is_on() -> None:
    """On the median of an arc of curvature kappa, moving straight along it, the least-squares
    preview curvature is kappa (y = (1 - cos(kappa s)) / kappa ~ kappa s^2 / 2 to 0.2 % here) and
    the wanted angle is the steady-state one, kappa (L + K v^2)."""
    driver = make_test_driver("preview")
    speed_mps, curvature = 20.0, 0.005
    arc_m = PREVIEW_SPACING_M * np.arange(1, N_PREVIEW + 1)
    observation = np.zeros(OBS_SIZE)
    observation[OBS_V_ETA] = speed_mps
    observation[PREVIEW_X_SLICE] = np.sin(curvature * arc_m) / curvature
    observation[PREVIEW_Y_SLICE] = (1.0 - np.cos(curvature * arc_m)) / curvature
    wanted = driver.wanted_steering(observation[None, :])[0]
    vehicle = DEFAULT_VEHICLE
    steady = curvature * (vehicle.wheelbase_m + vehicle.understeer_gradient_s2pm * speed_mps**2)
    assert wanted == pytest.approx(steady, rel=0.01)
    straight = observation.copy()
    straight[PREVIEW_X_SLICE], straight[PREVIEW_Y_SLICE] = arc_m, 0.0
    assert driver.wanted_steering(straight[None, :])[0] == 0.0


def test_the_spring_hands_settle_on_the_wanted_angle_with_an_overshoot() -> None:
    """Held on one view, the second-order hands settle at max tanh(theta / theta0) and overshoot it
    about as a damped spring does: exp(-zeta pi / sqrt(1 - zeta^2)), 9.5 % for zeta 0.6."""
    driver = make_test_driver("spring_hands", steer_noise_rad=0.0, force_noise_n=0.0)
    arc_m = PREVIEW_SPACING_M * np.arange(1, N_PREVIEW + 1)
    view = np.zeros((1, OBS_SIZE))
    view[0, OBS_V_ETA] = 20.0
    view[0, PREVIEW_X_SLICE], view[0, PREVIEW_Y_SLICE] = arc_m, 0.05 * arc_m  # a straight at 0.05 rad
    command, memory, angles = np.zeros((1, 2)), np.zeros((1, 4)), []
    for _ in range(1000):
        command, memory = driver._decide(view, view, command, memory, np.zeros((1, 2)))
        angles.append(command[0, 0])
    wanted = driver.max_rad * np.tanh(driver.aim_angle(view)[0] / driver.theta0_rad)
    assert angles[-1] == pytest.approx(wanted, rel=1e-6)
    expected = np.exp(-driver.zeta * np.pi / np.sqrt(1.0 - driver.zeta**2))
    assert max(angles) / wanted - 1.0 == pytest.approx(expected, abs=0.03)


def test_the_satisficing_driver_times_its_drift_out_of_the_band() -> None:
    """On a straight, on the median: no drift, no crossing; drifting sideways at v_y the band's edge
    is reached after band / v_y (to the 0.1 s grid of the check)."""
    driver = make_test_driver("satisficing")
    arc_m = PREVIEW_SPACING_M * np.arange(1, N_PREVIEW + 1)
    straight = np.zeros((1, OBS_SIZE))
    straight[0, OBS_V_ETA] = 20.0
    straight[0, PREVIEW_X_SLICE] = arc_m
    assert driver.time_to_line_crossing(straight)[0] == np.inf
    drifting = straight.copy()
    drifting[0, OBS_V_XI] = 0.4
    assert driver.time_to_line_crossing(drifting)[0] == pytest.approx(driver.band_m / 0.4, abs=0.11)
