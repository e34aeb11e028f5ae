"""A teacher's profile: its HMM lambda_Gamma (eq. 39), its own p, and the summary of its experience.

The profile is made once from the teacher's own rollouts (:data:`PROFILE_ROADS` seeded 2 km random
roads from :data:`PROFILE_ROAD_SEED`, the env's default start speed) and saved beside the teacher's
file (a preset's in ``profile_dir``):

* ``<teacher>.reference.npz`` - lambda_Gamma: a :class:`~hcs_gym.similarity.StochasticSimilarity`
  with the similarity study's settings (:func:`hcs_gym.similarity_study.study_similarity`) fitted on
  those rollouts, in the measure's own file format; ``hcs-gym teach --reference FILE`` replaces it;
* ``<teacher>.profile.npz`` (:mod:`hcs_gym.files`, format ``hcs-gym/teacher-profile``) - the teacher's
  own p (the mean p of eq. 39 over its rollouts' windows, the scale of "learned") for that reference
  (its SHA-256), and the novelty summary.

Novelty check: the teacher's experience is summarised in the feature space of an input
representation (the teacher's own for HCS and BC models, else :data:`NOVELTY_REPRESENTATION`) by the
mean and covariance of its rollouts' input vectors; a state's novelty is its Mahalanobis distance
to them, and a state farther than the :data:`NOVELTY_QUANTILE` quantile of the rollouts' own
distances is "far from the teacher's experience" (the advice is still given). Model files do not
keep their training inputs, so the teacher's rollouts stand for them: a model is best where it
drove itself, close to its demonstrations.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

import hcs_gym
from agents.teaching.runs import episode_of
from agents.teaching.teachers import Teacher
from hcs_gym.files import check_array, read_model_file, write_model_file
from hcs_gym.recording import DriverInfo, Episode, EpisodeRun
from hcs_gym.recording.recorder import random_road_options
from hcs_gym.representation import HistoryBuffer, InputRepresentation
from hcs_gym.similarity import StochasticSimilarity
from hcs_gym.similarity.monitor import window_probabilities
from hcs_gym.similarity_study import study_similarity

PROFILE_ROADS = 3
PROFILE_ROAD_SEED = 500
"""First random road of a teacher's own rollouts (roads no preset demonstration uses)."""
PROFILE_ROAD_LENGTH_M = 2000.0
NOVELTY_REPRESENTATION = InputRepresentation(n_s=2, n_c=2, n_r=15)
NOVELTY_QUANTILE = 0.99
WINDOW_SYMBOLS = 50
"""Symbols per window of p (eq. 39): 50 symbols span 408 samples, 8.2 s at 50 Hz."""
PROFILE_FORMAT = "hcs-gym/teacher-profile"
PROFILE_FORMAT_VERSION = 1
_RIDGE = 1e-6
"""Relative ridge added to the covariance's diagonal (a constant input has zero variance)."""


@dataclass(frozen=True)
class Novelty:
    """Mahalanobis distance of input vectors to the teacher's experience (module docstring)."""

    representation: InputRepresentation
    mean: np.ndarray
    precision: np.ndarray
    threshold: float
    """Distances above this are far from the teacher's experience."""

    @classmethod
    def fit(cls, representation: InputRepresentation, episodes: list[Episode]) -> Novelty:
        """The summary of the input vectors of ``episodes`` (every step)."""
        X = np.concatenate([representation.features(episode.observations[:-1]) for episode in episodes])
        mean = X.mean(axis=0)
        covariance = np.cov(X, rowvar=False)
        covariance += _RIDGE * (np.trace(covariance) / len(mean) + 1e-12) * np.eye(len(mean))
        precision = np.linalg.inv(covariance)
        novelty = cls(representation, mean, precision, 0.0)
        threshold = float(np.quantile(novelty.distances(X), NOVELTY_QUANTILE))
        return cls(representation, mean, precision, threshold)

    def distances(self, X: np.ndarray) -> np.ndarray:
        """Mahalanobis distances of input vectors (m, n_inputs)."""
        centred = np.atleast_2d(X) - self.mean
        return np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", centred, self.precision, centred), 0.0))

    def new_buffer(self) -> HistoryBuffer:
        """The history the online check keeps for one car."""
        return self.representation.new_buffer(1)

    def distance(self, buffer: HistoryBuffer, observation: np.ndarray) -> tuple[float, HistoryBuffer]:
        """Push ``observation`` (35,) into ``buffer``; its input vector's distance and the new buffer."""
        batch = np.asarray(observation, dtype=np.float32)[None, :]
        buffer = self.representation.push(buffer, batch)
        return float(self.distances(self.representation.online_features(buffer, batch))[0]), buffer


@dataclass(frozen=True)
class TeacherProfile:
    """lambda_Gamma, the teacher's own p and its novelty summary (module docstring)."""

    reference: StochasticSimilarity
    reference_path: Path | None
    teacher_p: float
    window_symbols: int
    novelty: Novelty


def teacher_rollouts(
    teacher: Teacher, n_roads: int = PROFILE_ROADS, road_length_m: float = PROFILE_ROAD_LENGTH_M
) -> list[Episode]:
    """The teacher's own runs on the profile roads (in memory)."""
    driver = DriverInfo(teacher.name, "scripted" if teacher.kind == "preset" else "model")
    env = gym.make(hcs_gym.ENV_ID)
    episodes = []
    try:
        for index in range(n_roads):
            seed = PROFILE_ROAD_SEED + index
            run = EpisodeRun(env, teacher.policy, random_road_options(seed, road_length_m), seed)
            run.play()
            episodes.append(episode_of(run, driver, index, f"{teacher.name}'s rollouts"))
    finally:
        env.close()
    return episodes


def mean_p(reference: StochasticSimilarity, episodes: list[Episode], window_symbols: int) -> float:
    """The mean p of eq. (39) over every full window of ``episodes`` (NaN if none is long enough)."""
    values = [
        window_probabilities(reference, reference.symboliser_.transform(episode), window_symbols)
        for episode in episodes
        if episode.n_steps >= reference.frame + (window_symbols - 1) * (reference.frame // 2)
    ]
    return float(np.mean(np.concatenate(values))) if values else float("nan")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def profile_paths(teacher: Teacher, profile_dir: Path) -> tuple[Path, Path]:
    """Where the teacher's reference and profile files live (module docstring)."""
    stem = f"preset-{teacher.name}" if teacher.path is None else teacher.path.stem
    directory = profile_dir if teacher.path is None else teacher.path.parent
    if teacher.path is not None and teacher.path.is_dir():
        directory, stem = teacher.path, "policy"
    return directory / f"{stem}.reference.npz", directory / f"{stem}.profile.npz"


def _read_profile(path: Path, reference_sha: str) -> tuple[float, int, Novelty] | None:
    """The saved teacher p, window and novelty, or None when they were made for another reference."""
    header, arrays = read_model_file(path, PROFILE_FORMAT, PROFILE_FORMAT_VERSION, what="teacher profile")
    if header.get("reference_sha256") != reference_sha:
        return None
    try:
        representation = InputRepresentation.from_dict(header["representation"])
        n = representation.n_inputs
        mean = check_array(arrays, "mean", (n,), path, why="the representation's inputs")
        precision = check_array(arrays, "precision", (n, n), path, why="the representation's inputs")
        novelty = Novelty(representation, mean, precision, float(header["threshold"]))
        return float(header["teacher_p"]), int(header["window_symbols"]), novelty
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f"{path}: damaged teacher profile ({error})") from None


def teacher_profile(
    teacher: Teacher,
    profile_dir: Path,
    reference: Path | None = None,
    window_symbols: int = WINDOW_SYMBOLS,
    n_roads: int = PROFILE_ROADS,
    road_length_m: float = PROFILE_ROAD_LENGTH_M,
) -> TeacherProfile:
    """The teacher's profile: read from beside its file, or made from its rollouts (``n_roads`` of
    ``road_length_m``) and saved there; ``reference`` replaces lambda_Gamma (the teacher's p is then
    measured against it)."""
    reference_path, path = profile_paths(teacher, profile_dir)
    if reference is not None:
        reference_path = Path(reference)
    rollouts: list[Episode] | None = None
    if reference_path.is_file():
        measure = StochasticSimilarity.load(reference_path)
    elif reference is not None:
        raise ValueError(f"--reference {reference}: no such file")
    else:
        rollouts = teacher_rollouts(teacher, n_roads, road_length_m)
        measure = study_similarity().fit(rollouts)
        reference_path = measure.save(reference_path)
    sha = _sha256(reference_path)
    saved = _read_profile(path, sha) if path.is_file() else None
    if saved is not None and saved[1] == window_symbols:
        return TeacherProfile(measure, reference_path, saved[0], window_symbols, saved[2])
    rollouts = rollouts if rollouts is not None else teacher_rollouts(teacher, n_roads, road_length_m)
    representation = teacher.representation or NOVELTY_REPRESENTATION
    novelty = Novelty.fit(representation, rollouts)
    teacher_p = mean_p(measure, rollouts, window_symbols)
    header = {
        "teacher": teacher.record(),
        "reference_sha256": sha,
        "teacher_p": teacher_p,
        "window_symbols": window_symbols,
        "representation": representation.to_dict(),
        "threshold": novelty.threshold,
        "quantile": NOVELTY_QUANTILE,
        "n_rollouts": len(rollouts),
    }
    arrays = {"mean": novelty.mean, "precision": novelty.precision}
    write_model_file(path, PROFILE_FORMAT, PROFILE_FORMAT_VERSION, header, arrays)
    return TeacherProfile(measure, reference_path, teacher_p, window_symbols, novelty)
