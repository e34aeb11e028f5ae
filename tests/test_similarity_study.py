"""The similarity study (hcs_gym.similarity_study, ``hcs-gym similarity``) on the shipped recordings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from agents.cli import main
from agents.scripted import preset
from hcs_gym.evaluation.table import Table
from hcs_gym.recording import DriverInfo, load, record
from hcs_gym.recording.shipped import shipped_recordings_dir
from hcs_gym.road import resolve_road
from hcs_gym.similarity_study import (
    AGGREGATE_FEATURES,
    Classification,
    GaussianBayesClassifier,
    Run,
    check_same_step,
    classify_by_aggregates,
    closest_pair,
    drives_like,
    drives_on_new_roads,
    held_out_label,
    load_driver_runs,
    model_label,
    model_rollouts,
    roll_out,
    run_study,
    similarity_ceiling,
    study_similarity,
    window_features,
)
from hcs_gym.similarity_study.aggregate import lateral_acceleration

RECORDINGS = shipped_recordings_dir()
DRIVERS = ("stan", "oliver", "nora", "tom", "tim")


def datasets(split: str, drivers: tuple[str, ...] = DRIVERS) -> list[Path]:
    return [RECORDINGS / f"{driver}-{split}-v0" for driver in drivers]


@pytest.fixture(scope="module")
def references() -> dict[str, list[Run]]:
    return load_driver_runs(datasets("train"))


@pytest.fixture(scope="module")
def held_out() -> dict[str, list[Run]]:
    return load_driver_runs(datasets("test"))


@pytest.fixture(scope="module")
def study(references, held_out):
    return run_study(references, held_out)


# --- the classification experiment ------------------------------------------------------------------
def test_similarity_classifies_every_held_out_run(study):
    similarity = study.classifications[0]
    assert similarity.key == "similarity"
    assert len(similarity.runs) == 15
    assert similarity.accuracy == 1.0
    np.testing.assert_array_equal(similarity.confusion(), 3 * np.eye(5, dtype=np.int64))
    assert np.all(similarity.margins > 0.0)
    assert {run.road for run in similarity.runs} == {f"random_road {seed}" for seed in (200, 201, 202)}


def test_bayes_classifiers_report_their_confusion_matrices(study):
    assert [c.key for c in study.classifications[1:]] == ["bayes-diagonal", "bayes-full"]
    for bayes in study.classifications[1:]:
        counts = bayes.confusion()
        assert counts.shape == (5, 5)
        np.testing.assert_array_equal(counts.sum(axis=1), [3] * 5)
        assert np.trace(counts) == bayes.correct.sum()
        assert bayes.accuracy == pytest.approx(np.trace(counts) / 15)
    assert study.pair == ("tom", "tim")
    for pair in study.pair_classifications:
        assert pair.classes == ("tom", "tim")
        assert pair.confusion().shape == (2, 2)
        assert [run.driver for run in pair.runs] == ["tom"] * 3 + ["tim"] * 3


def test_matched_pair_is_the_closest_in_aggregate_statistics(references):
    assert set(closest_pair(references)) == {"tom", "tim"}


def test_bayes_run_scores_are_sums_of_window_log_likelihoods(references, held_out):
    runs = held_out["tom"][:2]
    classifier = GaussianBayesClassifier("diagonal")
    result = classify_by_aggregates(references, runs, classifier, window_s=20.0)
    for run, scores in zip(runs, result.scores, strict=True):
        expected = classifier.log_likelihood(window_features(run, 20.0)).sum(axis=0)
        np.testing.assert_allclose(scores, expected, rtol=1e-12)


# --- the Table-3 matrix and the ceiling ----------------------------------------------------------------
def test_matrix_is_symmetric_with_unit_diagonal_and_one_codebook(study):
    sigma = np.asarray(study.matrix.sigma)
    assert list(study.matrix.labels)[:2] == ["stan", held_out_label("stan")]
    np.testing.assert_allclose(sigma, sigma.T, rtol=1e-14)  # eq. (14) is symmetric up to rounding
    np.testing.assert_array_equal(np.diag(sigma), np.ones(10))
    assert list(study.matrix.reference_groups) == list(study.matrix.labels)  # every group is recorded


def test_ceiling_is_read_from_the_matrix(study):
    labels = list(study.matrix.labels)
    for row in study.fidelity.rows():
        driver = row["driver"]
        expected = study.matrix.sigma[labels.index(driver), labels.index(held_out_label(driver))]
        assert row["ceiling_sigma"] == expected
        assert 0.0 < expected < 1.0


def test_rollout_of_the_recorded_driver_reproduces_its_recording(held_out):
    recorded = held_out["nora"][:1]
    rolled = roll_out(preset("nora", seed=2), drives_like(recorded), "nora", "nora again", progress=False)
    for again, original in zip(rolled, recorded, strict=True):
        np.testing.assert_array_equal(again.trajectory, original.trajectory)
        assert (again.road, again.end_reason, again.dt_s) == (
            original.road,
            original.end_reason,
            original.dt_s,
        )


def test_new_roads_keep_the_runs_conditions(held_out):
    """Drive k lies on random road seed + k, with the start speed, env and road length of run k mod n."""
    like = drives_like(held_out["nora"][:2])
    new = drives_on_new_roads(like, 3, 8000)
    assert [d.reset_options["road"]["seed"] for d in new] == [8000, 8001, 8002]
    for k, drive in enumerate(new):
        source = like[k % 2]
        assert drive.env_kwargs == source.env_kwargs
        assert {**drive.reset_options, "road": None} == {**source.reset_options, "road": None}
        assert resolve_road(drive.reset_options["road"]).length_m == pytest.approx(
            resolve_road(source.reset_options["road"]).length_m
        )
    with pytest.raises(ValueError, match="at least one drive and one road"):
        drives_on_new_roads([], 3, 8000)


def test_models_enter_the_matrix_as_policies(references, held_out):
    """Any SB3-style policy stands in for an HCS model: the scripted driver with a new noise seed is
    the perfect "model" of its preset. Adding models leaves the recorded cells (and the ceiling) as
    :func:`similarity_ceiling` gives them: the codebook comes from the recorded groups only."""
    drivers = ("stan", "nora", "tom")
    refs = {d: references[d] for d in drivers}
    held = {d: held_out[d] for d in drivers}
    policies = {"stan": preset("stan", seed=5), "nora": preset("nora", seed=5)}
    rollouts = model_rollouts(policies, refs, held, progress=False)
    assert [run.road for run in rollouts["stan"]] == [run.road for run in held["stan"]]
    assert all(run.source == model_label("stan") and run.completed for run in rollouts["stan"])
    result = run_study(refs, held, rollouts, bayes=())
    assert list(result.rollouts["end_reason"]) == ["road_end"] * 6
    labels = list(result.matrix.labels)
    assert labels.index(model_label("stan")) == labels.index(held_out_label("stan")) + 1
    fidelity = {row["driver"]: row for row in result.fidelity.rows()}
    for driver in policies:
        row = fidelity[driver]
        assert row["own_model_sigma"] > 0.5 * row["ceiling_sigma"]
        assert row["max_other_model_sigma"] < 0.1 * row["own_model_sigma"]
    assert np.isnan(fidelity["tom"]["own_model_sigma"])
    ceiling, recorded = similarity_ceiling(refs, held)
    rows = [labels.index(label) for label in recorded.labels]
    np.testing.assert_array_equal(np.asarray(result.matrix.sigma)[np.ix_(rows, rows)], recorded.sigma)
    np.testing.assert_array_equal(ceiling["ceiling_sigma"], result.fidelity["ceiling_sigma"])


class FullLeft:
    """An unstable "model": full left steering, no force."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.array([0.2, 0.0], dtype=np.float32), state


class LateNaN:
    """An unstable "model": drives straight, then returns NaN from the 30th call of an episode."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        calls = 0 if state is None or np.any(episode_start) else state
        command = [0.0, 0.0] if calls < 30 else [np.nan, 0.0]
        return np.array(command, dtype=np.float32), calls + 1


def test_unstable_models_are_results_not_crashes(references, held_out):
    refs = {d: references[d] for d in ("tom", "tim")}
    held = {d: held_out[d][:1] for d in ("tom", "tim")}
    rollouts = model_rollouts({"tom": FullLeft(), "tim": LateNaN()}, refs, held, progress=False)
    result = run_study(refs, held, rollouts, similarity=study_similarity(codebook_size=64))
    assert list(result.rollouts["end_reason"]) == ["off_road", "invalid_action"]
    assert list(result.rollouts["steps"])[1] == 30
    assert not result.rollouts["scored"].any()
    assert model_label("tom") not in result.matrix.labels
    assert np.isnan(result.fidelity["own_model_sigma"]).all()


# --- aggregate statistics and the Gaussian classifier ---------------------------------------------------
def test_lateral_acceleration_agrees_with_the_env(held_out):
    episode = load(RECORDINGS / "oliver-test-v0", episodes=[0])[0]
    ours = lateral_acceleration(episode.states, episode.metadata.dt_s)
    env = np.asarray(episode.infos["lat_accel_mps2"])[1:-1]  # row k + 1: over step k
    rms = np.sqrt(np.mean((ours - env) ** 2))
    assert rms < 0.02 * env.std()


def test_window_features_by_hand():
    dt = 0.02
    t = np.arange(2001) * dt
    trajectory = np.column_stack(
        [np.zeros_like(t), 20.0 + t, np.zeros_like(t), 0.01 * np.sin(t), np.full_like(t, -300.0)]
    )
    run = Run(trajectory, dt, "synthetic", "none", "by hand")
    features = window_features(run, window_s=20.0)
    assert features.shape == (2, len(AGGREGATE_FEATURES))
    named = dict(zip(AGGREGATE_FEATURES, features[1], strict=True))
    speed = 20.0 + t[1000:2000]
    assert named["v_eta_mps_mean"] == pytest.approx(speed.mean())
    assert named["v_eta_mps_std"] == pytest.approx(speed.std())
    assert named["force_n_mean"] == pytest.approx(-300.0)
    assert named["force_n_std"] == pytest.approx(0.0, abs=1e-9)
    assert named["force_n_abs_mean"] == pytest.approx(300.0)
    assert named["steer_rad_abs_mean"] == pytest.approx(np.abs(0.01 * np.sin(t[1000:2000])).mean())
    assert named["lat_accel_mps2_mean"] == pytest.approx(0.0, abs=1e-12)  # no yaw, no lateral velocity
    short = Run(trajectory[:300], dt, "synthetic", "none", "short")
    assert window_features(short, 20.0).shape == (1, len(AGGREGATE_FEATURES))


def test_gaussian_log_likelihoods_match_scipy():
    rng = np.random.default_rng(0)
    X = np.concatenate(
        [rng.normal(0.0, 1.0, (30, 3)), rng.normal(1.0, 2.0, (40, 3)) @ [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]]
    )
    y = ["a"] * 30 + ["b"] * 40
    test = rng.normal(0.5, 1.5, (7, 3))
    diagonal = GaussianBayesClassifier("diagonal").fit(X, y)
    for k, name in enumerate(("a", "b")):
        members = X[np.array(y) == name]
        expected = stats.norm.logpdf(test, members.mean(axis=0), members.std(axis=0, ddof=1)).sum(axis=1)
        np.testing.assert_allclose(diagonal.log_likelihood(test)[:, k], expected, rtol=1e-10)
    full = GaussianBayesClassifier("full", shrinkage=0.3).fit(X, y)
    for k, name in enumerate(("a", "b")):
        sample = np.cov(X[np.array(y) == name], rowvar=False)
        shrunk = 0.7 * sample + 0.3 * np.diag(np.diag(sample))
        expected = stats.multivariate_normal(X[np.array(y) == name].mean(axis=0), shrunk).logpdf(test)
        np.testing.assert_allclose(full.log_likelihood(test)[:, k], expected, rtol=1e-10)
    assert full.predict(test) == [full.classes_[k] for k in np.argmax(full.log_likelihood(test), axis=1)]


def test_unshrunk_full_covariance_of_too_few_samples_is_refused():
    X = np.random.default_rng(1).normal(size=(6, 5))
    with pytest.raises(ValueError, match="singular"):
        GaussianBayesClassifier("full", shrinkage=0.0).fit(X, ["a", "a", "a", "b", "b", "b"])
    with pytest.raises(ValueError, match="needs >= 2"):
        GaussianBayesClassifier().fit(X, ["a"] * 5 + ["b"])


@settings(max_examples=50, deadline=None)
@given(st.lists(st.integers(0, 2), min_size=1, max_size=12), st.integers(0, 2**32 - 1))
def test_confusion_counts_agree_with_accuracy(truth, seed):
    classes = ("a", "b", "c")
    runs = tuple(Run(np.zeros((2, 5)), 0.02, classes[k], "r", f"run {i}") for i, k in enumerate(truth))
    scores = np.random.default_rng(seed).normal(size=(len(truth), 3))
    result = Classification("test", "random scores", classes, runs, scores, "score")
    counts = result.confusion()
    assert counts.sum() == len(truth)
    np.testing.assert_array_equal(counts.sum(axis=1), np.bincount(truth, minlength=3))
    assert np.trace(counts) / len(truth) == pytest.approx(result.accuracy)
    assert np.all((result.margins > 0) == result.correct)
    pair = result.restricted(["a", "c"])
    assert len(pair.runs) == sum(k != 1 for k in truth)


# --- the command and bad input ---------------------------------------------------------------------------
def test_cli_prints_and_writes_matrix_report_and_pictures(tmp_path, capsys):
    out = tmp_path / "similarity"
    drivers = ("tom", "tim")
    argv = ["similarity", "--recordings", *map(str, datasets("train", drivers))]
    argv += ["--held-out", *map(str, datasets("test", drivers)), "--out", str(out), "--quiet"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "tom (held-out)" in printed and "similarity sigma (eq. 14)" in printed
    for name in ("similarity_matrix.csv", "similarity_matrix.png", "confusion.png", "classification.md"):
        assert (out / name).is_file(), name
    table = Table.from_csv(out / "similarity_matrix.csv")
    assert list(table["group"]) == [
        "tom",
        "tom (held-out)",
        "tim",
        "tim (held-out)",
    ]
    sigma = np.column_stack([table[label] for label in table["group"]])
    np.testing.assert_allclose(sigma, sigma.T, rtol=1e-14)
    assert (out / "similarity_matrix.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    runs = Table.from_csv(out / "classification_runs.csv")
    assert len(runs) == 6 and runs["similarity_correct"].all()
    assert "# Driver classification" in (out / "classification.md").read_text()


def test_cli_rolls_out_hcs_models_on_seeded_roads(tmp_path, capsys):
    from agents.imitation.hcs import HCSAgent
    from hcs_gym.representation import InputRepresentation

    episodes = load(RECORDINGS / "stan-train-v0", episodes=[0])
    agent = HCSAgent(InputRepresentation(2, 2, tau=2, delay=8), max_hidden_units=1, n_candidates=2)
    model = agent.fit(episodes).save(tmp_path / "stan.npz")  # trained on stan: its driver
    out = tmp_path / "out"
    argv = ["similarity", "--recordings", *map(str, datasets("train", ("stan", "tom")))]
    argv += ["--models", str(model), "--roads", "2", "--road-seed", "3", "--road-length", "300"]
    assert main([*argv, "--codebook-size", "32", "--out", str(out), "--quiet"]) == 0
    rollouts = Table.from_csv(out / "model_rollouts.csv")
    assert list(rollouts["model"]) == [model_label("stan")] * 2
    assert list(rollouts["road"]) == ["random_road 3", "random_road 4"]
    assert "nothing to classify" in capsys.readouterr().out
    assert main([*argv[:3], "--models", f"tom={model}", f"tom={model}", "--out", str(out)]) == 2
    assert "a second model of driver 'tom'" in capsys.readouterr().err


def test_unknown_dataset_is_named(tmp_path, capsys):
    missing = tmp_path / "no-such-dataset"
    with pytest.raises(ValueError, match="no-such-dataset"):
        load_driver_runs([RECORDINGS / "stan-train-v0", missing])
    assert main(["similarity", "--recordings", str(missing), "--out", str(tmp_path / "out")]) == 2
    assert str(missing) in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_recordings_with_another_step_period_are_refused(tmp_path):
    other = tmp_path / "stan-slow-v0"
    driver = preset("stan", seed=0)
    record(
        driver,
        DriverInfo.of(driver, "stan", "scripted"),
        other,
        n_episodes=1,
        road_seed=7,
        road_length_m=120.0,
        env_kwargs={"action_repeat": 2},
        progress=False,
    )
    with pytest.raises(ValueError, match=r"stan-slow-v0.*0\.04 s differs from 0\.02 s"):
        load_driver_runs([RECORDINGS / "tom-train-v0", other])
    runs = load_driver_runs([other])["stan"]
    with pytest.raises(ValueError, match="step period"):
        check_same_step(runs, expected_dt_s=0.02)


def test_held_out_runs_need_a_reference(references, held_out):
    with pytest.raises(ValueError, match="without reference"):
        run_study({"stan": references["stan"], "tom": references["tom"]}, {"tim": held_out["tim"]})
    with pytest.raises(ValueError, match="pair must be two different drivers"):
        run_study(references, held_out, pair=("tom", "tom"))
