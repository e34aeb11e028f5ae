"""Demonstrations: recorded episodes as an imitation model's training set, and what they tell of the driver.

:func:`load_episodes` reads dataset paths (``hcs_gym.recording.load``) and/or episode objects;
:func:`training_set` turns episodes into the (X, y) samples of an eq. (11) input representation
(:meth:`hcs_gym.representation.InputRepresentation.training_pairs`); :func:`steer_deadband` reads
the driver's steering deadband (rad) off the recordings (its control delay:
:func:`agents.imitation.estimation.estimate_delay`); :func:`driver_name` is the driver an episode's
metadata names.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence

import numpy as np

from hcs_gym.representation import EpisodeLike, InputRepresentation

EpisodeSource = EpisodeLike | str | os.PathLike[str]


def load_episodes(
    sources: EpisodeSource | Iterable[EpisodeSource], *, skip_damaged: bool = False
) -> list[EpisodeLike]:
    """Episodes from dataset paths (``hcs_gym.recording.load``, with its ``skip_damaged``) and/or episode
    objects; ValueError naming an episode imported from another simulator's log (it has no states to
    learn from)."""
    from hcs_gym.recording import load, require_env_recording

    if isinstance(sources, str | os.PathLike) or hasattr(sources, "observations"):
        sources = [sources]  # type: ignore[list-item]
    episodes: list[EpisodeLike] = []
    for source in sources:  # type: ignore[union-attr]
        if isinstance(source, str | os.PathLike):
            episodes.extend(load(source, skip_damaged=skip_damaged))
        elif hasattr(source, "observations") and hasattr(source, "commands"):
            episodes.append(source)
        else:
            raise ValueError(f"expected a dataset path or an episode, got {type(source).__name__}")
    for episode in episodes:
        require_env_recording(episode)  # an imported log has commands only
    if not episodes:
        raise ValueError("no episodes to train on")
    return episodes


HELD_SHARE = 0.1
"""Share of steering changes that must be exactly zero before :func:`steer_deadband` reads one."""


RAMP_SHARE = 0.5
"""Share of steering changes next to a same-sign change (the step before or after) above which the
steering ramps - a key held, a rate-limited hand - and :func:`steer_deadband` reads no deadband."""


def steer_deadband(episodes: EpisodeSource | Iterable[EpisodeSource]) -> float:
    """A driver's steering deadband (rad) read off its recordings: the 1st percentile of the non-zero
    steering changes at the steps where the command changes (the driver's decisions; the intended
    commands of a perturbed recording), when at least :data:`HELD_SHARE` of those decisions leave
    the steering exactly unchanged - corrections below the deadband are not made, so the smallest
    ones made mark it - and the steering moves by jumps: a ramp (a key held: a change at every step,
    more than :data:`RAMP_SHARE` of the changes next to one of the same sign) is not a deadband. Else
    0 (continuous or ramped steering). On the presets it reads 0.0120 rad for oliver (true 0.012),
    0.0061 for tim (true 0.006) and 0 for the others. ValueError without commands."""
    changes, ramped, moved_total = [], 0, 0
    for episode in load_episodes(episodes):
        intended = getattr(episode, "intended_commands", None)
        commands = np.asarray(episode.commands if intended is None else intended, dtype=np.float64)
        steps = np.diff(commands, axis=0)
        deciding = np.any(steps != 0.0, axis=1)
        changes.append(np.abs(steps[deciding, 0]))
        sign = np.sign(steps[:, 0])
        same = np.zeros(sign.size, dtype=bool)
        same[1:] |= (sign[1:] != 0.0) & (sign[1:] == sign[:-1])
        same[:-1] |= (sign[:-1] != 0.0) & (sign[:-1] == sign[1:])
        ramped += int(np.count_nonzero(same))
        moved_total += int(np.count_nonzero(sign))
    steer = np.concatenate(changes) if changes else np.zeros(0)
    if steer.size == 0:
        raise ValueError("no episode changes its command: the driver's steering deadband cannot be read")
    moved = steer[steer > 0.0]
    if moved.size == 0 or np.mean(steer == 0.0) < HELD_SHARE or ramped > RAMP_SHARE * moved_total:
        return 0.0
    return float(np.percentile(moved, 1))


def _source_name(episode: EpisodeLike, position: int) -> str:
    source = getattr(episode, "source", None)
    index = getattr(episode, "index", position)
    return f"{source} episode {index}" if source is not None else f"episode {position}"


def training_set(
    representation: InputRepresentation, episodes: Sequence[EpisodeLike]
) -> tuple[np.ndarray, np.ndarray]:
    """(X, y) of many episodes, concatenated (every episode checked, see ``training_pairs``)."""
    pairs = [
        representation.training_pairs(episode, _source_name(episode, i)) for i, episode in enumerate(episodes)
    ]
    return np.concatenate([x for x, _ in pairs]), np.concatenate([y for _, y in pairs])


def driver_name(episode: EpisodeLike) -> str:
    """The driver named by an episode's metadata, "unknown" without metadata."""
    metadata = getattr(episode, "metadata", None)
    return "unknown" if metadata is None else str(metadata.driver)
