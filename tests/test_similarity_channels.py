"""Channel roles, sample rates, codebook honesty and bad input of the similarity measure."""

from __future__ import annotations

import json
import warnings
from types import SimpleNamespace

import numpy as np
import pytest

from agents.cli import main
from hcs_gym.files import HEADER_ENTRY
from hcs_gym.recording.shipped import shipped_recordings_dir
from hcs_gym.similarity import SampledTrajectory, StochasticSimilarity, Symboliser
from hcs_gym.similarity.codebook_size import choose_codebook_size
from hcs_gym.similarity.resample import resample
from hcs_gym.similarity.synthetic import AGGRESSIVE, CALM, synthetic_trajectory
from hcs_gym.similarity.trajectories import ENV_CHANNELS
from hcs_gym.similarity.wrapper import HMMSimilarity
from tests.test_similarity_wrapper import ReplayEnv, run_episode

COMMANDS = ("command", "command")


@pytest.fixture(scope="module")
def calm() -> np.ndarray:
    return synthetic_trajectory(4_000, CALM, 1)


@pytest.fixture(scope="module")
def fitted(calm) -> StochasticSimilarity:
    return StochasticSimilarity(codebook_size=16, random_state=0).fit(calm)


def imported(commands: np.ndarray, dt_s: float) -> SimpleNamespace:
    """An imported episode as the loader gives it: commands only, ``states`` None, its own step."""
    return SimpleNamespace(states=None, commands=commands, metadata=SimpleNamespace(dt_s=dt_s))


def test_bare_arrays_need_roles_unless_in_the_env_layout(calm):
    commands = calm[:, 3:]
    with pytest.raises(ValueError, match=r"no channel roles.*channels=.*transforms="):
        StochasticSimilarity(codebook_size=8, random_state=0).fit(commands)
    by_roles = StochasticSimilarity(codebook_size=8, random_state=0, channels=COMMANDS).fit(commands)
    assert by_roles.symboliser_.transforms_ == ("fwt", "fwt")
    by_transforms = StochasticSimilarity(codebook_size=8, random_state=0, transforms=("fwt", "fwt"))
    assert by_transforms.fit(commands).symboliser_.channels_ == COMMANDS
    episode = StochasticSimilarity(codebook_size=8, random_state=0).fit(imported(commands, 0.02))
    np.testing.assert_array_equal(episode.reference_symbols_[0], by_roles.reference_symbols_[0])
    assert (
        StochasticSimilarity(codebook_size=8, random_state=0).fit(calm).symboliser_.channels_ == ENV_CHANNELS
    )
    with pytest.raises(ValueError, match=r"channels \('command', 'command'\).*channels \('state'"):
        StochasticSimilarity(codebook_size=8, random_state=0).fit(calm).score(imported(commands, 0.02))


def test_resampling_holds_commands_and_filters_states():
    t = np.arange(1_000) * 0.01
    values = np.column_stack([20.0 + np.sin(2 * np.pi * 0.5 * t), np.where(np.sin(t) > 0, 0.1, -0.1)])
    fast = SampledTrajectory(values, ("state", "command"), 0.01)
    slow = resample(fast, 0.02)
    assert slow.n_steps == 500 and slow.sample_period_s == 0.02
    assert set(np.unique(slow.values[:, 1])) == {-0.1, 0.1}  # bang-bang stays sharp
    np.testing.assert_array_equal(slow.values[:, 1], values[::2, 1])
    np.testing.assert_allclose(slow.values[10:-10, 0], values[::2, 0][10:-10], atol=1e-3)
    assert resample(fast, 0.01) is fast
    assert resample(slow, 1 / 60).n_steps == 600


def test_a_trajectory_at_another_rate_is_resampled_to_the_measure(fitted):
    drive = synthetic_trajectory(4_000, CALM, 2)
    fast = SampledTrajectory(
        resample(SampledTrajectory(drive, ENV_CHANNELS), 0.01).values, ENV_CHANNELS, 0.01
    )
    assert fitted.score(fast) == pytest.approx(fitted.score(drive), abs=0.1)
    slow = fitted.symbols(drive[::2], sample_period_s=0.04)  # 25 Hz, brought to the measure's 50 Hz
    assert slow[0].size == fitted.symbols(drive)[0].size
    mixed = StochasticSimilarity(codebook_size=8, random_state=0).fit([fast, drive])
    assert mixed.symboliser_.sample_period_s_ == 0.02  # the lowest reference rate


def test_saved_measure_keeps_roles_and_period(calm, tmp_path):
    measure = StochasticSimilarity(codebook_size=8, random_state=0, channels=COMMANDS, sample_period_s=0.05)
    path = measure.fit(calm[:, 3:]).save(tmp_path / "commands")
    header = json.loads(str(np.load(path, allow_pickle=False)[HEADER_ENTRY]))
    assert header["format_version"] == 3
    loaded = StochasticSimilarity.load(path)
    assert loaded.symboliser_.channels_ == COMMANDS and loaded.symboliser_.sample_period_s_ == 0.05
    other = synthetic_trajectory(2_000, AGGRESSIVE, 3)[:, 3:]
    assert loaded.score(other) == measure.score(other)
    with pytest.raises(ValueError, match=r"5 dimensions, the reference it is compared with has 2"):
        loaded.score(synthetic_trajectory(2_000, AGGRESSIVE, 3))


def test_codebook_holds_distinct_codewords_only():
    short = synthetic_trajectory(200, CALM, 4)  # 24 frames
    with pytest.warns(RuntimeWarning, match="only 24 distinct"):
        symboliser = Symboliser(codebook_size=512, random_state=0).fit(short)
    codewords = symboliser.codebook_.codewords
    assert symboliser.codebook_size_ == 24 == np.unique(codewords, axis=0).shape[0] == codewords.shape[0]
    auto = Symboliser(codebook_size="auto", random_state=0).fit(short)
    assert auto.codebook_size_ == 16 == choose_codebook_size([auto.features(short)]).size


def test_similarity_matrix_writes_no_file_unless_asked(fitted, calm, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    fitted.similarity_matrix({"a": calm, "b": synthetic_trajectory(2_000, AGGRESSIVE, 5)}, verbose=False)
    assert list(tmp_path.iterdir()) == []


def test_short_pieces_are_refused_or_skipped_and_counted(calm):
    pieces = [calm, calm[:10], synthetic_trajectory(3_000, CALM, 6)]
    with pytest.raises(
        ValueError, match=r"reference\[1\] \(10 samples\): shorter than one frame.*min_frames"
    ):
        StochasticSimilarity(codebook_size=8, random_state=0).fit(pieces)
    with pytest.warns(RuntimeWarning, match="skipped 1 of 3"):
        skipping = StochasticSimilarity(codebook_size=8, random_state=0, min_frames=1).fit(pieces)
    assert skipping.symboliser_.n_skipped_ == 1 and skipping.reference_symbols_[1].size == 2
    with pytest.raises(ValueError, match="no piece of trajectories is left"):
        skipping.score([calm[:10]])


def test_nan_names_trajectory_step_and_channel(calm):
    broken = calm.copy()
    broken[123, 4] = np.inf
    with pytest.raises(ValueError, match=r"reference\[1\] holds NaN/inf .*step 123, channel 4: command"):
        StochasticSimilarity(codebook_size=8, random_state=0).fit([calm, broken])


@pytest.mark.parametrize("reference", [np.zeros((400, 5)), np.tile([1.0, 20.0, 0.0, 0.0, 500.0], (400, 1))])
def test_reference_without_variation_is_refused(reference):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match=r"no variation in channels.*sigma would be 1 for anything"):
            StochasticSimilarity(codebook_size=8, random_state=0).fit(reference)


def test_one_frame_gives_no_sigma(fitted, calm):
    assert fitted.symbols(calm[:16])[0].size == 1
    with pytest.raises(ValueError, match=r"1 symbol .*cannot give a sigma"):
        fitted.score(calm[:16])
    assert np.isfinite(fitted.score(calm[:24]))  # two symbols


def test_wrapper_records_commands_only_for_a_commands_only_measure(calm):
    measure = StochasticSimilarity(codebook_size=8, n_states=2, random_state=0).fit(
        imported(calm[:, 3:], 0.02)
    )
    drive = synthetic_trajectory(1_001, CALM, 7)
    env = HMMSimilarity(ReplayEnv(drive[:, :3], n_steps=1_000), measure)
    info = run_episode(env, drive[:, 3:])[0][-1]
    assert env.trajectory.shape == (1_000, 2)
    assert info["hmm_similarity"] == measure.score(env.trajectory.astype(np.float64), channels=COMMANDS)


def test_cli_one_driver_and_a_reused_measure(tmp_path, capsys):
    recordings = shipped_recordings_dir()
    argv = ["similarity", "--recordings", str(recordings / "stan-train-v0")]
    argv += ["--held-out", str(recordings / "stan-test-v0"), "--codebook-size", "16", "--quiet"]
    measure = tmp_path / "stan-measure.npz"
    assert main([*argv, "--out", str(tmp_path / "first"), "--save-measure", str(measure)]) == 0
    printed = capsys.readouterr().out
    assert "classification needs two drivers" in printed and "stan (held-out)" in printed
    assert measure.is_file()
    assert main([*argv[:5], "--measure", str(measure), "--out", str(tmp_path / "again"), "--quiet"]) == 0
    first = (tmp_path / "first" / "similarity_matrix.json").read_text()
    assert (
        json.loads((tmp_path / "again" / "similarity_matrix.json").read_text())["sigma"]
        == json.loads(first)["sigma"]
    )
    assert main([*argv, "--out", str(tmp_path / "third"), "--save-measure", str(measure)]) == 2
    assert "already exists" in capsys.readouterr().err
