"""An :class:`~hcs_gym.recording.recorder.EpisodeRun` in memory as a recorded Episode.

The teaching loop and a teacher's profile score runs they never write (skill criteria, the
similarity measure, p): :func:`episode_of` gives them the same named arrays ``load`` would return.
"""

from __future__ import annotations

from pathlib import Path

from hcs_gym.layout import STATE_SLICE
from hcs_gym.recording import DriverInfo, Episode, EpisodeRun
from hcs_gym.recording.loader import INTENDED_ACTION_INFO


def episode_of(run: EpisodeRun, driver: DriverInfo, index: int = 0, source: str = "<in memory>") -> Episode:
    """``run`` (ended or not) as an Episode of ``driver``."""
    arrays = run.arrays(truncate_unfinished=True)
    infos = dict(arrays.infos)
    intended = infos.pop(INTENDED_ACTION_INFO, None)
    return Episode(
        states=arrays.observations[:-1, STATE_SLICE],
        commands=arrays.actions,
        observations=arrays.observations,
        poses=infos.get("pose"),
        intended_commands=None if intended is None else intended[1:],
        rewards=arrays.rewards,
        infos=infos,
        metadata=run.metadata(driver),
        source=Path(source),
        index=index,
    )
