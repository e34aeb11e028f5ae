"""The input representation (eq. 11, 32-35): offline = online, target shifts, road points, bad input."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hcs_gym
from agents.scripted import preset
from hcs_gym.layout import OBS_SIZE, PREVIEW_SPACING_M
from hcs_gym.recording import DriverInfo, Perturbation, load, record
from hcs_gym.representation import InputRepresentation, check_compatible, road_point_indices

SHORT_ROAD = {"length_m": 300.0}


@pytest.fixture(scope="module")
def episodes(tmp_path_factory: pytest.TempPathFactory) -> list:
    """Two short recorded episodes of the scripted 'oliver' preset (coarse commands, a delay)."""
    driver = preset("oliver", seed=1)
    path = tmp_path_factory.mktemp("rec") / "oliver-short"
    record(
        driver,
        DriverInfo.of(driver, "oliver", "scripted"),
        path,
        n_episodes=2,
        road_seed=40,
        road_length_m=300.0,
        progress=False,
    )
    return load(path)


def _indexed_episode(n_steps: int) -> np.ndarray:
    """Observations whose every value names its step: o_k[0:3] = k (state x_k), o_k[3:5] = k - 1
    (command u_{k-1}, -1 at reset), preview values = k. Commands u_k = k."""
    steps = np.arange(n_steps + 1, dtype=np.float32)
    obs = np.repeat(steps[:, None], OBS_SIZE, axis=1)
    obs[:, 3:5] = steps[:, None] - 1.0
    return obs


@dataclasses.dataclass(frozen=True)
class _Arrays:
    observations: np.ndarray
    commands: np.ndarray
    intended_commands: np.ndarray | None = None


@pytest.mark.parametrize(
    "rep",
    [
        InputRepresentation(2, 2),
        InputRepresentation(3, 1, n_r=5, tau=3, delay=2),
        InputRepresentation(1, 4, n_r=4, tau=2, delay=0),
        InputRepresentation(0, 0, n_r=1),
    ],
    ids=str,
)
def test_offline_and_online_give_identical_vectors(episodes, rep):
    """Two cars driven in one batch (the second starting its episode 7 steps later, and restarted by
    episode_start) read exactly the rows the offline features build."""
    first, second = (episode.observations for episode in episodes)
    offline = [rep.features(first), rep.features(second)]
    buffer = rep.new_buffer(2)
    lag = 7
    n = min(len(first), len(second) + lag)
    for k in range(n):
        obs = np.stack([first[k], second[max(k - lag, 0)]])
        buffer = rep.push(buffer, obs, episode_start=np.array([k == 0, k == lag]))
        online = rep.online_features(buffer, obs)
        assert np.array_equal(online[0], offline[0][k])
        if k >= lag:
            assert np.array_equal(online[1], offline[1][k - lag])


def test_push_leaves_the_given_buffer_unchanged(episodes):
    rep = InputRepresentation(2, 2, tau=2)
    obs = episodes[0].observations
    buffer = rep.push(rep.new_buffer(1), obs[:1])
    before = buffer.copy()
    rep.push(buffer, obs[1:2])
    assert np.array_equal(buffer.rows, before.rows) and np.array_equal(buffer.steps, before.steps)


def test_tau_3_delay_2_labels_step_k_with_the_command_applied_at_k_plus_4():
    """Eq. (11): u[(k+1) tau + delay] with the article's u[j] = our u_{j-1}: u_{k + tau + delay - 1}."""
    rep = InputRepresentation(n_s=2, n_c=3, n_r=15, tau=3, delay=2)
    assert rep.target_offset == 4 and rep.history_steps == 6
    n_steps = 40
    obs = _indexed_episode(n_steps)
    X, y = rep.training_pairs(_Arrays(obs, np.repeat(np.arange(n_steps, dtype=np.float32)[:, None], 2, 1)))
    k = np.arange(6, n_steps - 4)  # history inside the episode, target recorded
    assert np.array_equal(y, np.column_stack([k + 4, k + 4]))
    names = rep.feature_names
    column = {name: X[:, i] for i, name in enumerate(names)}
    assert np.array_equal(column["v_xi[k]"], k) and np.array_equal(column["theta_dot[k-3]"], k - 3)
    assert np.array_equal(column["delta[k]"], k - 1)  # o_k holds u_{k-1}, the article's u[k]
    assert np.array_equal(column["P_f[k-6]"], k - 7)
    assert names[:6] == ("v_xi[k-3]", "v_xi[k]", "v_eta[k-3]", "v_eta[k]", "theta_dot[k-3]", "theta_dot[k]")
    assert names[6:12] == ("delta[k-6]", "delta[k-3]", "delta[k]", "P_f[k-6]", "P_f[k-3]", "P_f[k]")


@pytest.mark.parametrize(("tau", "delay", "offset"), [(1, 0, 0), (1, 5, 5), (2, 0, 1), (5, 1, 5), (8, 5, 12)])
def test_target_offset_is_tau_plus_delay_minus_one(tau, delay, offset):
    rep = InputRepresentation(1, 1, tau=tau, delay=delay)
    obs = _indexed_episode(60)
    commands = np.repeat(np.arange(60, dtype=np.float32)[:, None], 2, 1)
    _, y = rep.training_pairs(_Arrays(obs, commands))
    assert rep.target_offset == offset
    assert np.array_equal(y[:, 0], np.arange(60 - offset) + offset)


def test_intended_commands_are_the_targets_and_applied_ones_the_inputs():
    rep = InputRepresentation(1, 2, tau=1, delay=1)
    obs = _indexed_episode(30)
    applied = np.repeat(np.arange(30, dtype=np.float32)[:, None], 2, 1)
    intended = applied + 1000.0
    X, y = rep.training_pairs(_Arrays(obs, applied, intended))
    k = np.arange(1, 29)
    assert np.array_equal(y[:, 1], k + 1 + 1000.0)
    assert np.array_equal(X[:, rep.feature_names.index("P_f[k]")], k - 1)


def test_missing_history_repeats_the_first_observation():
    rep = InputRepresentation(3, 3, tau=2)
    features = rep.features(_indexed_episode(10))
    names = rep.feature_names
    assert features[1, names.index("v_eta[k-4]")] == 0.0 and features[1, names.index("v_eta[k]")] == 1.0
    assert features[5, names.index("v_eta[k-4]")] == 1.0


def test_road_points_are_chosen_evenly_from_the_fifteen():
    assert np.array_equal(road_point_indices(15), np.arange(15))
    assert np.array_equal(road_point_indices(5) + 1, [3, 6, 9, 12, 15])
    assert np.allclose(InputRepresentation(1, 1, n_r=3).road_distances_m, [100 / 3, 200 / 3, 100.0])
    for n_r in range(1, 16):
        chosen = road_point_indices(n_r)
        ideal = np.arange(1, n_r + 1) * 100.0 / n_r
        assert chosen[-1] == 14 and len(set(chosen)) == n_r
        assert np.max(np.abs((chosen + 1) * PREVIEW_SPACING_M - ideal)) <= PREVIEW_SPACING_M / 2 + 1e-9
    rep = InputRepresentation(1, 1, n_r=5)
    obs = _indexed_episode(3)
    obs[:, 5:35] = np.arange(30)  # x_j = j - 1, y_j = 15 + j - 1
    assert np.array_equal(rep.features(obs)[0, -10:], [2, 5, 8, 11, 14, 17, 20, 23, 26, 29])


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 12), st.integers(0, 12), st.integers(1, 15), st.integers(1, 6), st.integers(0, 9))
def test_the_number_of_inputs_is_eq_35(n_s, n_c, n_r, tau, delay):
    rep = InputRepresentation(n_s, n_c, n_r, tau, delay)
    assert rep.n_inputs == 3 * n_s + 2 * n_c + 2 * n_r == len(rep.feature_names)
    assert rep.features(_indexed_episode(5)).shape == (6, rep.n_inputs)
    assert InputRepresentation.from_dict(rep.to_dict()) == rep


def test_a_recorded_perturbed_episode_gives_intended_targets(tmp_path):
    driver = preset("stan", seed=1)
    path = record(
        driver,
        DriverInfo.of(driver, "stan", "scripted"),
        tmp_path / "p",
        n_episodes=1,
        road_seed=3,
        road_length_m=150.0,
        perturbation=Perturbation(),
        progress=False,
    )
    (episode,) = load(path)
    rep = InputRepresentation(2, 2, tau=2, delay=7)
    _, y = rep.training_pairs(episode)
    steps = rep.sample_steps(episode.n_steps) + rep.target_offset
    assert np.array_equal(y, episode.intended_commands[steps])
    assert not np.array_equal(y, episode.commands[steps])


# --- bad input -----------------------------------------------------------------------------------
def test_too_little_history_for_the_episode_is_an_error(episodes):
    short = _Arrays(episodes[0].observations[:21], episodes[0].commands[:20])
    X, _ = InputRepresentation(2, 2, tau=4, delay=4).training_pairs(short)  # needs 4 + 7 + 1 = 12 steps
    assert len(X) == 9
    with pytest.raises(ValueError, match=r"the short one: 20 steps are too few.*at least 25 steps"):
        InputRepresentation(5, 5, tau=4, delay=5).training_pairs(short, "the short one")


def test_recordings_of_another_step_or_layout_are_rejected(episodes):
    episode = episodes[0]
    metadata = episode.metadata
    slow = dataclasses.replace(episode, metadata=dataclasses.replace(metadata, dt_s=0.08))
    with pytest.raises(ValueError, match=r"rec.*step of 0.08 s.*0.02 s.*action_repeat"):
        InputRepresentation(2, 2).training_pairs(slow, "rec")
    other = dataclasses.replace(episode, metadata=dataclasses.replace(metadata, env_id="Other-v3"))
    with pytest.raises(ValueError, match=r"Other-v3.*observation layout"):
        check_compatible(other)
    narrow = _Arrays(episode.observations[:, :34], episode.commands)
    with pytest.raises(ValueError, match=r"shape \(\d+, 34\).*35 values"):
        InputRepresentation(2, 2).training_pairs(narrow)


def test_bad_parameters_and_shapes():
    for kwargs, name in (
        ({"n_s": -1, "n_c": 1}, "n_s"),
        ({"n_s": 1, "n_c": 1, "tau": 0}, "tau"),
        ({"n_s": 1, "n_c": 1, "n_r": 16}, "n_r"),
        ({"n_s": 1.5, "n_c": 1}, "n_s"),
        ({"n_s": 1, "n_c": 1, "delay": -2}, "delay"),
    ):
        with pytest.raises(ValueError, match=name):
            InputRepresentation(**kwargs)
    rep = InputRepresentation(2, 2)
    with pytest.raises(ValueError, match=r"\(n, 35\)"):
        rep.features(np.zeros(35))
    with pytest.raises(ValueError, match="2 cars"):
        rep.push(rep.new_buffer(2), np.zeros((3, 35)))


def test_a_live_env_observation_fits():
    env = gym.make(hcs_gym.ENV_ID, random_road=SHORT_ROAD)
    obs, _ = env.reset(seed=0)
    rep = InputRepresentation(2, 2)
    features = rep.online_features(rep.push(rep.new_buffer(1), obs[None]), obs[None])
    assert features.shape == (1, 40) and np.array_equal(features[0, -30:], obs[5:])
