"""Does sigma tell people apart from their own command logs? The split-half protocol on logs of people.

A person's log is commands sampled at irregular times (a human-driven simulator logs at 8-14 Hz with
pauses). The protocol (:func:`people_similarity`):

1. each log is split at time gaps > ``max_gap_s`` (1 s) into pieces (:func:`split_at_gaps`), every
   piece resampled to ``rate_hz`` (10 Hz) by zero-order hold (:func:`resample_hold`);
2. the person's samples are cut into a first and a second half by samples, each half a group of
   pieces (:func:`split_halves`); pieces shorter than one frame are dropped;
3. one measure (default: the study's settings with both channels as commands, FWT PSD) is fitted
   on all halves together - ``similarity_matrix(groups, reference_groups=all)``, as the Table-3 study
   fits one codebook on all drivers - giving sigma (eq. 14) between every two halves;
4. a person *wins* when sigma between their halves exceeds sigma between either half and every half
   of every other person; a half is *classified correctly* when its most similar other half is the
   same person's (:class:`PeopleResult`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from hcs_gym.similarity import StochasticSimilarity
from hcs_gym.similarity_study.table3 import study_similarity

MAX_GAP_S = 1.0
"""A log is cut into pieces where two samples are more than this apart, s."""
RATE_HZ = 10.0
"""Rate the pieces are resampled to, Hz."""
COMMAND_CHANNELS = ("command", "command")
"""Steering and throttle - brake are both commands (sequency, FWT, PSD)."""
HALVES = ("first", "second")


@dataclass(frozen=True, eq=False)
class CommandLog:
    """One person's command log: sample times (s, increasing) and (n, channels) commands."""

    person: str
    times_s: np.ndarray
    commands: np.ndarray

    def __post_init__(self) -> None:
        times = np.asarray(self.times_s, dtype=np.float64)
        commands = np.asarray(self.commands, dtype=np.float64)
        if commands.ndim == 1:
            commands = commands[:, None]
        if times.ndim != 1 or commands.ndim != 2 or commands.shape[0] != times.shape[0]:
            raise ValueError(
                f"log of {self.person!r}: times {times.shape} and commands {commands.shape} must give one "
                "row of commands per sample time"
            )
        if times.shape[0] < 2 or not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0.0):
            raise ValueError(f"log of {self.person!r}: needs >= 2 finite, strictly increasing sample times")
        if not np.all(np.isfinite(commands)):
            raise ValueError(f"log of {self.person!r}: commands hold NaN/inf")
        object.__setattr__(self, "times_s", times)
        object.__setattr__(self, "commands", commands)


def split_at_gaps(times_s: np.ndarray, max_gap_s: float = MAX_GAP_S) -> list[slice]:
    """Slices of the samples between gaps longer than ``max_gap_s``."""
    cuts = np.flatnonzero(np.diff(times_s) > max_gap_s) + 1
    bounds = [0, *cuts.tolist(), len(times_s)]
    return [slice(a, b) for a, b in pairwise(bounds)]


def resample_hold(times_s: np.ndarray, values: np.ndarray, rate_hz: float = RATE_HZ) -> np.ndarray:
    """``values`` on a ``rate_hz`` grid from the first sample time to the last, zero-order hold."""
    grid = times_s[0] + np.arange(int(np.floor((times_s[-1] - times_s[0]) * rate_hz)) + 1) / rate_hz
    index = np.searchsorted(times_s, grid + 1e-9, side="right") - 1
    return values[np.clip(index, 0, len(times_s) - 1)]


def log_pieces(log: CommandLog, max_gap_s: float = MAX_GAP_S, rate_hz: float = RATE_HZ) -> list[np.ndarray]:
    """The log's pieces between gaps, each resampled to ``rate_hz``: (T_i, channels) arrays."""
    return [
        resample_hold(log.times_s[s], log.commands[s], rate_hz) for s in split_at_gaps(log.times_s, max_gap_s)
    ]


def split_halves(
    pieces: Sequence[np.ndarray], min_samples: int = 16
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(first half, second half) of the pieces' samples in order, cut by samples (a piece may be cut);
    pieces shorter than ``min_samples`` are dropped. ValueError when a half is left empty."""
    lengths = np.array([len(p) for p in pieces])
    middle = int(lengths.sum()) // 2
    first, second, seen = [], [], 0
    for piece in pieces:
        cut = int(np.clip(middle - seen, 0, len(piece)))
        first.append(piece[:cut])
        second.append(piece[cut:])
        seen += len(piece)
    halves = ([p for p in first if len(p) >= min_samples], [p for p in second if len(p) >= min_samples])
    if not halves[0] or not halves[1]:
        raise ValueError(
            f"a half has no piece of {min_samples} samples or more (pieces of {lengths.tolist()})"
        )
    return halves


def people_similarity_defaults(random_state: int) -> StochasticSimilarity:
    """The study's measure (:func:`~hcs_gym.similarity_study.table3.study_similarity`) for command logs:
    two command channels at :data:`RATE_HZ`, seed ``random_state``."""
    return study_similarity(
        channels=COMMAND_CHANNELS, sample_period_s=1.0 / RATE_HZ, random_state=random_state
    )


@dataclass(frozen=True, eq=False)
class PeopleResult:
    """sigma between the halves of people's logs and what it identifies.

    Attributes:
        people: the people, in order; halves are ordered (person 0 first, person 0 second, ...).
        sigma: (2P, 2P) sigma between every two halves.
        n_symbols: codebook size the measure used.
    """

    people: tuple[str, ...]
    sigma: np.ndarray
    n_symbols: int

    @property
    def wins(self) -> np.ndarray:
        """(P,) bool: sigma(own halves) > sigma(either half, any half of another person)."""
        sigma, n = self.sigma, len(self.people)
        out = np.zeros(n, dtype=bool)
        for p in range(n):
            own = [2 * p, 2 * p + 1]
            others = [j for j in range(2 * n) if j not in own]
            out[p] = sigma[own[0], own[1]] > sigma[np.ix_(own, others)].max()
        return out

    @property
    def correct(self) -> np.ndarray:
        """(2P,) bool: the most similar other half is the same person's."""
        sigma = self.sigma.copy()
        np.fill_diagonal(sigma, -np.inf)
        return np.argmax(sigma, axis=1) // 2 == np.arange(sigma.shape[0]) // 2


def people_similarity(
    logs: Sequence[CommandLog],
    similarity: StochasticSimilarity | None = None,
    *,
    random_state: int = 0,
    max_gap_s: float = MAX_GAP_S,
    rate_hz: float = RATE_HZ,
) -> PeopleResult:
    """Run the protocol (module docstring) on ``logs`` of different people; ``similarity`` (unfitted)
    carries the settings, default :func:`people_similarity_defaults` with ``random_state``."""
    names = [log.person for log in logs]
    if len(names) < 2 or len(set(names)) != len(names):
        raise ValueError(f"the protocol needs logs of two or more different people, got {names}")
    similarity = people_similarity_defaults(random_state) if similarity is None else similarity
    groups = {}
    for log in logs:
        try:
            halves = split_halves(log_pieces(log, max_gap_s, rate_hz), similarity.min_samples)
        except ValueError as error:
            raise ValueError(f"log of {log.person!r}: {error}") from None
        groups.update({f"{log.person} {half}": pieces for half, pieces in zip(HALVES, halves, strict=True)})
    matrix = similarity.similarity_matrix(groups, reference_groups=list(groups), path=None, verbose=False)
    return PeopleResult(tuple(names), np.asarray(matrix.sigma), similarity.matrix_symboliser_.n_symbols)
