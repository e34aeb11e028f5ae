"""The driver-classification experiment (article, end of "Model Validation").

"We collect driving data from five individuals over three different roads, and then attempt to
correctly classify each individual's data. While the similarity measure correctly classifies every
run, the more traditional Bayes optimal classifier incorrectly classifies about 1/3 of all the runs."

Each driver's *reference* is its training recordings; each *held-out* run (another road, another
noise seed) is assigned to one reference by

* :func:`classify_by_similarity`: the reference of highest sigma (eq. 14). One scaling and codebook are
  fitted on all reference runs together (the held-out runs never shape the symbols), one HMM per
  reference (its runs jointly) and one per held-out run, with the settings of the
  :class:`~hcs_gym.similarity.StochasticSimilarity` given - all through its ``similarity_matrix``;
* :func:`classify_by_aggregates`: a Gaussian Bayes classifier
  (:class:`~hcs_gym.similarity_study.bayes.GaussianBayesClassifier`, equal priors) on aggregate
  statistics of 20 s windows (:mod:`~hcs_gym.similarity_study.aggregate`), fitted on the windows of each
  driver's reference runs; a held-out run goes to the class of highest summed window log-likelihood.

Both return a :class:`Classification`: scores, predictions, accuracy, confusion matrix, and
:meth:`Classification.restricted` to a subset of drivers - e.g. the matched pair, where only the two
references are candidates. :func:`closest_pair` finds the pair of drivers whose aggregate statistics
are most alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from hcs_gym.evaluation.table import Table
from hcs_gym.similarity import StochasticSimilarity
from hcs_gym.similarity_study.aggregate import DEFAULT_WINDOW_S, window_features
from hcs_gym.similarity_study.bayes import GaussianBayesClassifier
from hcs_gym.similarity_study.runs import Run, RunGroups, check_same_step
from hcs_gym.similarity_study.table3 import study_similarity


@dataclass(frozen=True, eq=False)
class Classification:
    """Held-out runs assigned to classes (drivers) by the highest score.

    Attributes:
        key: a short file-name-safe name of the method (``similarity``, ``bayes-diagonal``, ...).
        method: what classified, in words.
        classes: the candidate drivers, the columns of ``scores``.
        runs: the held-out runs, the rows of ``scores``.
        scores: (n_runs, n_classes) - sigma, or a summed log-likelihood (nats); higher is likelier.
        score_name: what the scores are.
    """

    key: str
    method: str
    classes: tuple[str, ...]
    runs: tuple[Run, ...]
    scores: np.ndarray
    score_name: str

    def __post_init__(self) -> None:
        scores = np.array(self.scores, dtype=np.float64)
        if scores.shape != (len(self.runs), len(self.classes)):
            raise ValueError(
                f"scores must be (runs, classes) = ({len(self.runs)}, {len(self.classes)}), "
                f"got {scores.shape}"
            )
        unknown = [run.source for run in self.runs if run.driver not in self.classes]
        if unknown:
            raise ValueError(f"held-out runs of drivers without a reference: {unknown}")
        scores.flags.writeable = False
        object.__setattr__(self, "scores", scores)

    @property
    def truth(self) -> tuple[str, ...]:
        """Each run's driver."""
        return tuple(run.driver for run in self.runs)

    @property
    def predicted(self) -> tuple[str, ...]:
        """Each run's class of highest score (the first on ties)."""
        return tuple(self.classes[k] for k in np.argmax(self.scores, axis=1))

    @property
    def correct(self) -> np.ndarray:
        """(n_runs,) bool: prediction equals the driver."""
        return np.array([p == t for p, t in zip(self.predicted, self.truth, strict=True)], dtype=bool)

    @property
    def accuracy(self) -> float:
        """Fraction of runs classified correctly."""
        return float(self.correct.mean())

    @property
    def margins(self) -> np.ndarray:
        """(n_runs,) score of the true class minus the best other class (> 0: correct)."""
        true = np.array([self.classes.index(t) for t in self.truth])
        rows = np.arange(len(self.runs))
        others = self.scores.copy()
        others[rows, true] = -np.inf
        return self.scores[rows, true] - others.max(axis=1)

    def confusion(self) -> np.ndarray:
        """(K, K) int counts: row = true driver, column = predicted driver (order of ``classes``)."""
        index = {name: k for k, name in enumerate(self.classes)}
        counts = np.zeros((len(self.classes), len(self.classes)), dtype=np.int64)
        for truth, predicted in zip(self.truth, self.predicted, strict=True):
            counts[index[truth], index[predicted]] += 1
        return counts

    def restricted(self, classes: Sequence[str]) -> Classification:
        """The same scores with only ``classes`` as candidates, over the runs of those drivers."""
        missing = [name for name in classes if name not in self.classes]
        if missing or len(set(classes)) != len(classes) or not classes:
            raise ValueError(f"restrict to distinct classes among {list(self.classes)}, got {list(classes)}")
        columns = [self.classes.index(name) for name in classes]
        rows = [i for i, run in enumerate(self.runs) if run.driver in classes]
        return Classification(
            self.key,
            f"{self.method}, {' vs '.join(classes)} only",
            tuple(classes),
            tuple(self.runs[i] for i in rows),
            self.scores[np.ix_(rows, columns)],
            self.score_name,
        )

    def confusion_table(self) -> Table:
        """The confusion matrix as a table: column ``driver`` (true) and one count column per prediction."""
        counts = self.confusion()
        return Table(
            {"driver": list(self.classes), **{f"-> {c}": counts[:, k] for k, c in enumerate(self.classes)}}
        )

    def runs_table(self) -> Table:
        """One row per held-out run: source, road, driver, prediction, correct, margin, every score."""
        return Table(
            {
                "run": [run.source for run in self.runs],
                "road": [run.road for run in self.runs],
                "driver": list(self.truth),
                "predicted": list(self.predicted),
                "correct": self.correct,
                "margin": self.margins,
                **{f"{self.score_name} {c}": self.scores[:, k] for k, c in enumerate(self.classes)},
            }
        )


def check_runs(references: RunGroups, held_out: Sequence[Run]) -> None:
    """ValueError unless there are >= 2 non-empty references, >= 1 held-out run, and one step period."""
    if len(references) < 2:
        raise ValueError(f"classification needs at least two drivers' references, got {list(references)}")
    empty = [name for name, runs in references.items() if not runs]
    if empty:
        raise ValueError(f"references without runs: {empty}")
    if not held_out:
        raise ValueError("no held-out runs to classify")
    check_same_step([*(r for runs in references.values() for r in runs), *held_out])


def classify_by_similarity(
    references: RunGroups,
    held_out: Sequence[Run],
    similarity: StochasticSimilarity | None = None,
) -> Classification:
    """Assign every held-out run to the reference of highest sigma (module docstring).

    ``similarity`` carries the settings (frame, codebook size, HMM states, restarts, random_state);
    default: :func:`~hcs_gym.similarity_study.table3.study_similarity`. A fitted one (a saved measure)
    brings its own scaling and codebook, used instead of one fitted on the references.
    """
    check_runs(references, held_out)
    similarity = study_similarity() if similarity is None else similarity
    names = list(references)
    run_keys = [f"held-out run {i}" for i in range(len(held_out))]
    groups = {
        **{name: list(runs) for name, runs in references.items()},
        **dict(zip(run_keys, held_out, strict=True)),
    }
    reference_groups = None if similarity.fitted else names
    matrix = similarity.similarity_matrix(groups, reference_groups=reference_groups, verbose=False)
    scores = np.asarray(matrix.sigma)[len(names) :, : len(names)]
    return Classification(
        "similarity", "similarity sigma (eq. 14)", tuple(names), tuple(held_out), scores, "sigma"
    )


def reference_windows(references: RunGroups, window_s: float) -> tuple[np.ndarray, list[str]]:
    """Aggregate features of every window of every reference run, and each window's driver."""
    features = {
        name: np.concatenate([window_features(run, window_s) for run in runs])
        for name, runs in references.items()
    }
    X = np.concatenate(list(features.values()))
    y = [name for name, rows in features.items() for _ in range(rows.shape[0])]
    return X, y


def classify_by_aggregates(
    references: RunGroups,
    held_out: Sequence[Run],
    classifier: GaussianBayesClassifier | None = None,
    window_s: float = DEFAULT_WINDOW_S,
) -> Classification:
    """Assign every held-out run by a Gaussian Bayes classifier on aggregate statistics (module docstring).

    ``classifier`` (default diagonal covariance) is fitted here on the references' windows.
    """
    check_runs(references, held_out)
    classifier = GaussianBayesClassifier() if classifier is None else classifier
    X, y = reference_windows(references, window_s)
    classifier.fit(X, y)
    scores = classifier.group_log_likelihood([window_features(run, window_s) for run in held_out])
    method = f"Bayes classifier on aggregate statistics ({classifier.describe()}, {window_s:g} s windows)"
    key = f"bayes-{classifier.covariance}"
    return Classification(key, method, classifier.classes_, tuple(held_out), scores, "log-likelihood")


def closest_pair(references: RunGroups, window_s: float = DEFAULT_WINDOW_S) -> tuple[str, str]:
    """The two drivers whose mean aggregate statistics are closest, in units of the pooled
    within-driver standard deviation of each feature (the matched pair of a set of drivers)."""
    if len(references) < 2:
        raise ValueError(f"a pair needs at least two drivers, got {list(references)}")
    X, y = reference_windows(references, window_s)
    labels = np.array(y, dtype=object)
    names = list(references)
    means = np.array([X[labels == name].mean(axis=0) for name in names])
    within = np.concatenate([X[labels == name] - means[k] for k, name in enumerate(names)])
    scale = np.maximum(within.std(axis=0), np.finfo(np.float64).tiny)
    distance = {
        (a, b): float(np.linalg.norm((means[i] - means[j]) / scale))
        for (i, a), (j, b) in combinations(enumerate(names), 2)
    }
    first, second = min(distance, key=distance.__getitem__)
    return first, second
