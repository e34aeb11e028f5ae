"""``hcs-gym model-me`` headless with a synthetic person, and its answers to too little or bad driving."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pygame
import pytest

from agents.cli import main
from agents.imitation.estimation import DelayEstimate
from agents.model_me import training as training_module
from agents.model_me.split import (
    EARLY_OFF_ROAD_S,
    MIN_RUN_M,
    NotEnoughDrivingError,
    runs_missing,
    split_runs,
)
from agents.model_me.training import (
    CANDIDATE_DELAYS_STEPS,
    CANDIDATE_HISTORY,
    CHOICE_MARGIN,
    FALLBACK_SPAN_STEPS,
    HISTORY,
    Candidate,
    PersonalSettings,
    candidate_windows,
    choose_command_history,
    covering_history,
    personal_agent,
    pick_candidate,
)
from agents.scripted import LaneKeepingDriver
from hcs_gym.layout import DT_S, OBS_STEER, OBS_V_ETA
from hcs_gym.recording import load, session
from hcs_gym.recording.session import Phase, SessionFrame, drive_session

KEYS = {"left": pygame.K_LEFT, "right": pygame.K_RIGHT, "gas": pygame.K_UP, "brake": pygame.K_DOWN}


class SyntheticPerson:
    """Holds the arrow keys as a person would: steers toward the preview points (pure pursuit) and
    throttles to a target speed, acting on what it saw a lognormal reaction time ago (redrawn at every
    change of keys); posts KEYDOWN/KEYUP events, and lifts every key at the start of a run."""

    def __init__(
        self, seed: int = 0, reaction_s: float = 0.25, spread: float = 0.3, cruise_mps: float = 24.0
    ):
        self.rng = np.random.default_rng(seed)
        self.aim = LaneKeepingDriver(cruise_speed_mps=cruise_mps)
        self.median_steps, self.spread = reaction_s / DT_S, spread
        self.seen: list[np.ndarray] = []
        self.held: set[str] = set()
        self.lag = self._lag()
        self.last_frame = (-1, 0)

    def _lag(self) -> int:
        return max(1, round(self.median_steps * self.rng.lognormal(0.0, self.spread)))

    def _hold(self, keys: set[str]) -> None:
        for key in keys - self.held:
            pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=KEYS[key]))
        for key in self.held - keys:
            pygame.event.post(pygame.event.Event(pygame.KEYUP, key=KEYS[key]))
        self.held = keys

    def see(self, observation: np.ndarray, start: bool) -> None:
        """One frame: remember what is seen, decide on what was seen ``lag`` frames ago."""
        if start:
            self.seen = []
            self._hold(set())
        self.seen.append(np.asarray(observation, dtype=np.float64))
        if len(self.seen) <= self.lag:
            return
        perceived, now = self.seen[-1 - self.lag][None], self.seen[-1]
        steer = float(self.aim.steering(perceived)[0])
        speed = float(self.aim.target_speed(perceived)[0])
        keys = set()
        if abs(steer - now[OBS_STEER]) > 0.01:
            keys.add("left" if steer > now[OBS_STEER] else "right")
        if now[OBS_V_ETA] < speed - 0.5:
            keys.add("gas")
        elif now[OBS_V_ETA] > speed + 2.0:
            keys.add("brake")
        if keys != self.held:
            self._hold(keys)
            self.lag = self._lag()

    def at_the_window(self, frame: SessionFrame) -> None:
        """The drive window's ``on_frame``: Enter at every prompt, the arrow keys while driving."""
        if frame.phase in (Phase.WAITING, Phase.ENDED, Phase.SUMMARY):
            pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_RETURN))
        elif frame.phase is Phase.DRIVING:
            run, step = self.last_frame
            self.see(frame.observation, start=frame.run != run or frame.step <= step)
            self.last_frame = (frame.run, frame.step)


@pytest.fixture
def person(monkeypatch: pytest.MonkeyPatch) -> Iterator[SyntheticPerson]:
    """A synthetic person at the keyboard of every drive window model-me opens: each frame it sees what
    the window shows and posts its key events, which the window's input reads."""
    pygame.display.init()
    pygame.event.clear()
    synthetic = SyntheticPerson()

    def watched(*args, **kwargs):  # type: ignore[no-untyped-def]
        return drive_session(*args, on_frame=synthetic.at_the_window, **kwargs)

    monkeypatch.setattr(session, "drive_session", watched)
    yield synthetic
    pygame.event.clear()


TINY = ["--countdown", "0", "--road-length", "400", "--hidden", "2", "--unseen", "1", "--codebook-size", "16"]
TINY += ["--quiet"]


def test_a_synthetic_person_gets_a_model_of_their_driving(
    person: SyntheticPerson, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "me"
    argv = ["model-me", "--name", "sam", "--out", str(out), "--headless", *TINY, "--presets", "stan"]
    assert main([*argv, "--runs", "4", "--check-delay"]) == 0  # clean runs 0, 2; perturbed 1, 3
    printed = capsys.readouterr().out
    episodes = load(out / "sam-v0")
    assert len(episodes) == 4 and all(e.metadata.driver_kind == "human" for e in episodes)
    assert [e.intended_commands is not None for e in episodes] == [False, True, False, True]
    assert "held out 2" in printed and "validation run:  3" in printed
    report = out / "sam-report"
    for name in ("driving.csv", "similarity.csv", "report.md", "similarity_matrix.png", "sam_commands.png"):
        assert (report / name).is_file(), name
    assert (out / "sam.npz").is_file()
    text = (report / "report.md").read_text()
    assert "your held-out runs (ceiling)" in text and "sam's HCS model" in text and "stan" in text
    assert "control delay" in text and "checked in closed loop" in text and "command history checked" in text


def _episode(index: int, seconds: float, metres: float, end: str = "road_end", perturbed: bool = False):
    """A stand-in for a recorded episode: what the split reads."""
    steps = round(seconds / DT_S)
    metadata = SimpleNamespace(end_reason=end, perturbation={"seed": 0} if perturbed else None)
    return SimpleNamespace(
        index=index,
        n_steps=steps,
        sample_period_s=DT_S,
        metadata=metadata,
        intended_commands=np.zeros((steps, 2)) if perturbed else None,
        infos={"arc_length_m": np.linspace(0.0, metres, steps + 1)},
    )


def test_one_short_run_says_how_much_more_to_drive() -> None:
    with pytest.raises(NotEnoughDrivingError, match=r"drive 3 more run\(s\) of at least 400 m"):
        split_runs([_episode(0, 20.0, 250.0)])
    # with the alternating perturbation schedule the count follows the runs to come
    assert runs_missing(0, 0, lambda k: k % 2 == 1) == 3
    assert runs_missing(2, 0, lambda k: False) == 1
    assert runs_missing(2, 1, lambda k: False) == 0


def test_a_run_off_road_in_the_first_seconds_is_kept_but_excluded_with_a_note() -> None:
    runs = [_episode(0, 3.0, 30.0, end="off_road")] + [_episode(i, 40.0, MIN_RUN_M) for i in range(1, 4)]
    split = split_runs(runs)
    assert split.excluded == [runs[0]]
    assert all(run is not runs[0] for run in [*split.training, *split.validation, *split.references])
    assert any("run 0 left the road after 3.0 s" in note and "excluded" in note for note in split.notes)
    assert [r.index for r in split.held_out] == [3] and [r.index for r in split.validation] == [2]
    assert [r.index for r in split.training] == [1] and [r.index for r in split.references] == [1, 2]
    late = _episode(4, EARLY_OFF_ROAD_S + 5.0, MIN_RUN_M, end="off_road")
    assert all(run is not late for run in split_runs([*runs, late]).excluded)  # off road later: kept


def test_the_split_uses_perturbed_runs_for_training_and_validation() -> None:
    runs = [_episode(i, 40.0, MIN_RUN_M, perturbed=i % 2 == 1) for i in range(4)]
    split = split_runs(runs)
    assert [r.index for r in split.references] == [0] and [r.index for r in split.held_out] == [2]
    assert [r.index for r in split.validation] == [3] and [r.index for r in split.training] == [0, 1]


def test_model_me_with_too_little_driving_prints_how_much_more(
    person: SyntheticPerson, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "me"
    argv = ["model-me", "--name", "kim", "--out", str(out), "--headless", *TINY, "--presets"]
    assert main([*argv, "--runs", "1"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert error[0].startswith("hcs-gym model-me: error: not enough driving to model you")
    assert "drive 2 more run(s) of at least 400 m" in error[0]
    assert len(load(out / "kim-v0")) == 1  # the run is kept
    # rerunning appends to the same dataset, on the next road
    assert main([*argv, "--runs", "1"]) == 2
    assert "drive 1 more run(s)" in capsys.readouterr().err
    assert [e.metadata.road_spec["source"]["seed"] for e in load(out / "kim-v0")] == [300, 301]


@pytest.mark.parametrize(
    ("bad", "named"),
    [
        (["--name", "1x"], "--name"),
        (["--name", "stan", "--presets", "stan"], "preset"),
        (["--road-length", "300"], "--road-length must be >= 400"),
        (["--runs", "-1"], "--runs"),
        (["--speed", "-3"], "--speed"),
        (["--runs", "0"], "no runs recorded yet"),
    ],
)
def test_bad_options_are_refused_before_anything_is_written(
    bad: list[str], named: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["model-me", "--name", "ann", "--out", str(tmp_path / "me"), "--headless", *bad]
    assert main(argv) == 2
    assert named in capsys.readouterr().err
    assert not (tmp_path / "me").exists()


def test_without_a_display_and_without_headless_it_refuses(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    assert main(["model-me", "--name", "ann", "--out", str(tmp_path / "me")]) == 2
    assert "--headless" in capsys.readouterr().err
    assert not (tmp_path / "me").exists()


def test_an_uncertain_delay_is_covered_by_the_state_history() -> None:
    exact = DelayEstimate(8, 0.5, "perturbation response", 20.0)
    assert covering_history(exact) == (8, HISTORY)  # read to the step: the presets' recipe
    assert covering_history(DelayEstimate(9, 2.0, "perturbation response", 5.0)) == (6, 8)  # 6 .. 13 back
    assert covering_history(DelayEstimate(1, 1.5, "perturbation response", 5.0)) == (0, 5)
    fallback = DelayEstimate(0, float("nan"), "fallback", 0.0, warning="no clear delay")
    assert covering_history(fallback) == (0, HISTORY + FALLBACK_SPAN_STEPS)
    agent = personal_agent(6, 0.0, hidden=2, state_history=8)
    assert (agent.representation.delay, agent.representation.n_s, agent.representation.n_c) == (6, 8, 2)


def test_the_closed_loop_check_replaces_a_reading_only_by_a_clear_margin() -> None:
    windows = candidate_windows((8, HISTORY))
    assert windows[0] == (8, HISTORY, HISTORY) and len(windows) == 1 + len(CANDIDATE_DELAYS_STEPS)
    expected = [(d, CANDIDATE_HISTORY, HISTORY) for d in CANDIDATE_DELAYS_STEPS]
    assert windows[1:] == expected
    assert len(candidate_windows((10, CANDIDATE_HISTORY))) == len(CANDIDATE_DELAYS_STEPS)  # no twin

    def candidates(*values: float) -> list[Candidate]:
        return [Candidate(d, HISTORY, v, v, 1.0) for d, v in zip(range(len(values)), values, strict=True)]

    near = candidates(0.50, 0.50 + CHOICE_MARGIN / 2, 0.2)
    assert pick_candidate(near, delay_read=True) is near[0]  # within the margin: the reading stands
    assert pick_candidate(near, delay_read=False) is near[1]  # the fallback is only a guess
    clear = candidates(0.50, 0.1, 0.50 + 2 * CHOICE_MARGIN)
    assert pick_candidate(clear, delay_read=True) is clear[2]
    tied = candidates(0.3, 0.3, 0.3)
    assert pick_candidate(tied, delay_read=False) is tied[0]


def test_the_command_history_is_dropped_only_by_a_clear_margin(monkeypatch: pytest.MonkeyPatch) -> None:
    """n_c = 0 replaces the recipe's 2 only when its closed-loop value is better by more than the
    margin; both are checked at the settings' delay and n_s, and the note gives both figures."""
    settings = estimated_settings_of(delay=7, state_history=4)
    evaluated: list[tuple[int, int, int]] = []

    def scores(values: dict[int, float]) -> None:
        def check(*args: object) -> list[Candidate]:
            windows = list(args[2])  # type: ignore[call-overload]
            evaluated.extend(windows)
            return [Candidate(d, s, values[c], values[c], 1.0, c) for d, s, c in windows]

        monkeypatch.setattr(training_module, "checked_candidates", check)

    scores({HISTORY: 0.5, 0: 0.5 + CHOICE_MARGIN / 2})
    kept, candidates = choose_command_history([], [object()], settings)
    assert kept.command_history == HISTORY and "kept n_c 2" in kept.notes[-1]
    assert evaluated == [(7, 4, HISTORY), (7, 4, 0)] and len(candidates) == 2
    scores({HISTORY: 0.5, 0: 0.5 + 2 * CHOICE_MARGIN})
    dropped, _ = choose_command_history([], [object()], settings)
    assert dropped.command_history == 0 and "chosen n_c 0" in dropped.notes[-1]
    assert (dropped.delay_steps, dropped.state_history) == (7, 4)
    evaluated.clear()  # a window the delay check already evaluated is not trained again
    before = Candidate(7, 4, 0.5, 0.5, 1.0, HISTORY)
    _, reused = choose_command_history([], [object()], settings, checked=[before])
    assert evaluated == [(7, 4, 0)] and reused[0] is before
    agent = personal_agent(7, 0.0, hidden=2, state_history=4, command_history=0)
    assert agent.representation.n_c == 0


def estimated_settings_of(delay: int, state_history: int) -> PersonalSettings:
    """Settings as :func:`estimated_settings` would give them, without recordings."""
    return PersonalSettings(delay, state_history, 0.0, ["control delay read"], 1.5)
