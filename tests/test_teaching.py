"""Teaching (agents.teaching, hcs-gym teach): the drive loop with a virtual teacher, driven headless by
the apprentice instead of a keyboard; the recorded advice, flags and p(t); the teacher loader's refusals."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pygame
import pytest

import hcs_gym
from agents.cli import main
from agents.scripted import preset
from agents.teaching.advice import Advisor
from agents.teaching.apprentice import Apprentice
from agents.teaching.coach import FAR_TEXT, Coach
from agents.teaching.profile import TeacherProfile, teacher_profile, teacher_rollouts
from agents.teaching.report import teaching_report
from agents.teaching.teachers import TEACHER_FORMATS, load_teacher
from agents.teaching.tone import AdviceTone
from hcs_gym.files import write_model_file
from hcs_gym.recording import load
from hcs_gym.recording.schema import ADVICE_INFO, ADVICE_ON_INFO, LEARNING_P_INFO, EpisodeMetadata
from hcs_gym.recording.session import Phase, SessionFrame, drive_session
from hcs_gym.render import Renderer
from hcs_gym.similarity import StochasticSimilarity
from hcs_gym.similarity.monitor import window_probabilities

WINDOW = 5
"""Symbols per window of p in these tests (16 + 8 x 4 = 48 samples)."""


@pytest.fixture(scope="module")
def profile(tmp_path_factory: pytest.TempPathFactory) -> TeacherProfile:
    """preset:stan's profile with a small lambda_Gamma (8 codewords, 4 states) on one 300 m rollout."""
    directory = tmp_path_factory.mktemp("profile")
    teacher = load_teacher("preset:stan")
    rollouts = teacher_rollouts(teacher, 1, 300.0)
    reference = StochasticSimilarity(codebook_size=8, n_states=4, random_state=0).fit(rollouts)
    path = reference.save(directory / "small.reference.npz")
    return teacher_profile(teacher, directory, path, WINDOW, n_roads=1, road_length_m=300.0)


def _post(key: int) -> None:
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key))


class Supervisor:
    """Presses Enter to start, H (advice off) at step ``switch_at`` and Esc at step ``end_at``."""

    def __init__(self, switch_at: int, end_at: int) -> None:
        self.switch_at, self.end_at = switch_at, end_at

    def __call__(self, frame: SessionFrame) -> None:
        if frame.phase is Phase.WAITING:
            _post(pygame.K_RETURN)
        elif frame.phase is Phase.DRIVING and frame.step == self.switch_at:
            _post(pygame.K_h)
        elif frame.phase is Phase.DRIVING and frame.step == self.end_at:
            _post(pygame.K_ESCAPE)


def test_the_apprentice_drives_the_teach_loop_and_the_advice_flags_and_p_are_recorded(
    event_queue, tmp_path, profile, monkeypatch
) -> None:
    overlays = []

    def no_drawing(self, pose, speed_mps, steer_rad, force_N, hud_lines=(), overlay=None):
        overlays.append((list(hud_lines), overlay))

    monkeypatch.setattr(Renderer, "draw", no_drawing)
    coach = Coach(Advisor([load_teacher("preset:stan")]), profile)
    apprentice = Apprentice(coach)
    out = tmp_path / "taught"
    switch_at, end_at = 60, 150
    drive_session(
        "apprentice",
        out,
        road_length_m=300.0,
        countdown_s=0.0,
        render_mode="rgb_array",
        on_frame=Supervisor(switch_at, end_at),
        companion=coach,
        driver_policy=apprentice,
    )
    (episode,) = load(out)
    meta = episode.metadata
    assert meta.driver_kind == "scripted" and meta.schema_version == 4 and episode.n_steps == end_at
    assert meta.teaching["advice_switches"] == [[switch_at, False]]
    flags = episode.infos[ADVICE_ON_INFO]
    assert flags.dtype == bool and flags[:switch_at].all() and not flags[switch_at:].any()
    # the advice is the teacher's command for each observation, as the teacher would drive them
    teacher, state = preset("stan"), None
    expected = []
    for k, observation in enumerate(episode.observations):
        command, state = teacher.predict(observation, state, np.array([k == 0]))
        expected.append(command)
    np.testing.assert_array_equal(episode.infos[ADVICE_INFO], np.array(expected))
    # while the advice is on the apprentice acts halfway between its prediction and the advice
    assert apprentice.updates == switch_at
    # p(t): NaN until the first window of 5 symbols, then the offline windows of the recorded run
    p = episode.infos[LEARNING_P_INFO]
    first = 16 + 8 * (WINDOW - 1)
    assert np.isnan(p[:first]).all() and np.isfinite(p[first:]).all()
    symbols = profile.reference.symboliser_.transform(episode)
    offline = window_probabilities(profile.reference, symbols, WINDOW)
    online = p[first:][np.r_[True, np.diff(p[first:]) != 0]]
    np.testing.assert_allclose(online, offline[: len(online)], rtol=1e-12)
    # the HUD: the teaching line, ghost markers and the path while on; the p plot
    driving = [(lines, overlay) for lines, overlay in overlays if overlay.ghost is not None]
    assert driving and all("TEACHER stan" in lines[1] and "advice ON" in lines[1] for lines, _ in driving)
    assert driving[-1][1].path_world.shape[1] == 2 and len(driving[-1][1].path_world) > 50
    assert overlays[-1][1].ghost is None and "advice OFF" in overlays[-1][0][1]
    assert len(overlays[-1][1].p_history) > 0
    text = teaching_report(out, tmp_path / "report")
    assert "| 0 | session_ended |" in text and (tmp_path / "report" / "p_t.png").stat().st_size > 5_000


def test_the_follow_only_apprentice_never_learns_and_rls_converges_to_a_constant_advice() -> None:
    class Constant:
        current_advice = np.array([0.01, 500.0])
        advice_on = True

    env = gym.make(hcs_gym.ENV_ID)
    observation, _ = env.reset(seed=1)
    learner, follower = Apprentice(Constant()), Apprentice(Constant(), learn=False)
    states: list = [None, None]
    for k in range(300):
        for i, apprentice in enumerate((learner, follower)):
            _, states[i] = apprentice.predict(observation, states[i], np.array([k == 0]))
        observation, *_ = env.step(np.array([0.01, 500.0], dtype=np.float32))
    env.close()
    assert follower.updates == 0 and not follower.theta.any()
    Constant.advice_on = False  # alone, the learner now drives close to the advice it learned
    command, _ = learner.predict(observation, states[0])
    np.testing.assert_allclose(command, [0.01, 500.0], rtol=0.05, atol=2e-4)
    command, _ = follower.predict(observation, states[1])
    assert abs(command[1] - 500.0) > 200.0  # its own law


def test_advisor_blends_and_the_path_leaves_the_env_as_it_was() -> None:
    stan, oliver = load_teacher("preset:stan"), load_teacher("preset:oliver")
    env = gym.make(hcs_gym.ENV_ID)
    observation, _ = env.reset(seed=3)
    for _ in range(30):
        observation, *_ = env.step(np.array([0.0, 3000.0], dtype=np.float32))
    mean, closest = Advisor([stan, oliver], "mean"), Advisor([stan, oliver], "closest")
    a, b = mean.advise(observation), closest.advise(observation)
    np.testing.assert_allclose(a.command, a.per_teacher.mean(axis=0))
    assert b.chosen in (0, 1) and np.array_equal(b.command, b.per_teacher[b.chosen])
    before = env.unwrapped.car_state
    path = mean.path(env)
    assert np.array_equal(env.unwrapped.car_state, before) and len(path) == 101
    np.testing.assert_allclose(path[0], before[:2])
    assert np.linalg.norm(path[-1] - path[0]) > 20.0  # 2 s at about 20 m/s
    env.close()
    with pytest.raises(ValueError, match="blend must be one of"):
        Advisor([stan], "median")


def test_far_from_the_teachers_experience_is_flagged(profile) -> None:
    novelty = profile.novelty
    assert novelty.distances(novelty.mean[None, :])[0] == 0.0
    far = novelty.mean + 50 * np.sqrt(np.diag(np.linalg.inv(novelty.precision)))
    assert novelty.distances(far[None, :])[0] > novelty.threshold
    assert "teacher's experience" in FAR_TEXT


def test_teacher_files_that_cannot_teach_are_refused_by_name_before_the_window(tmp_path, capsys, profile):
    text = tmp_path / "notes.npz"
    text.write_text("not a model")
    measure = profile.reference_path  # an hcs-gym file, but no policy
    damaged = write_model_file(tmp_path / "damaged.npz", "hcs-gym/hcs-agent", 2, {}, {})
    out = tmp_path / "never"
    for bad, problem in (
        (text, "not an hcs-gym policy (no hcs-gym model file"),
        (measure, "not an hcs-gym policy (a 'hcs-gym/stochastic-similarity' file"),
        (damaged, "damaged.npz"),
        (tmp_path / "missing.npz", "no such file"),
        ("preset:nobody", "unknown preset 'nobody'"),
    ):
        argv = ["teach", "--teacher", str(bad), "--driver", "pat", "--headless", "--out", str(out)]
        assert main(argv) == 2
        error = capsys.readouterr().err
        assert error.startswith(f"hcs-gym teach: error: teacher {bad}") and problem in error, error
        assert not out.exists()
    assert set(TEACHER_FORMATS.values()) == {"hcs", "bc", "rl"}


def test_teach_refuses_without_a_display_unless_headless(monkeypatch, tmp_path, capsys) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    assert main(["teach", "--teacher", "preset:stan", "--driver", "pat", "--out", str(tmp_path / "x")]) == 2
    assert "hcs-gym teach: error: teach needs a real display" in capsys.readouterr().err


def test_a_tone_on_a_dummy_audio_driver_does_not_fail(monkeypatch) -> None:
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    tone = AdviceTone()
    for difference in (0.0, 0.02, -0.05, None):
        tone.update(difference)
    tone.close()
    assert AdviceTone.pitch_hz(0.001) == 0.0 and AdviceTone.pitch_hz(0.05) > AdviceTone.pitch_hz(-0.05) > 0


def test_version_3_metadata_loads_without_a_teaching_record() -> None:
    document = json.loads(
        EpisodeMetadata(
            "pat",
            "human",
            {},
            None,
            None,
            {},
            None,
            {"state": [0, 0, 0]},
            None,
            0.02,
            "HCSDriving-v0",
            0,
            {},
            "0",
            "t",
            0,
            None,
            None,
        ).to_json()
    )
    del document["teaching"]
    document["schema_version"] = 3
    assert EpisodeMetadata.from_json(json.dumps(document), "old").teaching is None


def test_a_measure_with_an_automatic_codebook_size_saves_and_loads(tmp_path, profile) -> None:
    rollouts = teacher_rollouts(load_teacher("preset:stan"), 1, 300.0)
    measure = StochasticSimilarity(codebook_size="auto", n_states=4, random_state=0).fit(rollouts)
    loaded = StochasticSimilarity.load(measure.save(tmp_path / "auto.npz"))
    assert loaded.symboliser_.codebook_size_ == measure.symboliser_.codebook_size_
    assert isinstance(Path(profile.reference_path), Path)


def test_the_commands_names_match_the_teaching_modules() -> None:
    from agents.commands import teach
    from agents.teaching import advice, profile

    assert teach.BLEND_NAMES == advice.BLENDS and teach.WINDOW_SYMBOLS == profile.WINDOW_SYMBOLS


def test_a_policy_for_another_observation_layout_is_refused_by_the_probe() -> None:
    from agents.teaching.teachers import _probe

    class Other:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            if np.shape(observation) != (40,):
                raise ValueError(f"observation must have shape (40,), got {np.shape(observation)}")
            return np.zeros(2), None

    class Wide:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.zeros(3), None

    with pytest.raises(
        ValueError, match=r"made for another observation layout \(observation must have shape"
    ):
        _probe(Other())
    with pytest.raises(ValueError, match=r"gives commands of shape \(3,\)"):
        _probe(Wide())
