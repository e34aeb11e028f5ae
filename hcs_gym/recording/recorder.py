"""Record any SB3-style policy (or a person, see :mod:`hcs_gym.recording.session`) in HCSDriving-v0.

:class:`EpisodeRun` plays one episode step by step and keeps what Minari stores (observations
o_0..o_T, actions u_0..u_{T-1}, rewards, end flags, and every per-step info key with the reset's
info first); :func:`record` runs a policy for N episodes on seeded random roads and commits each
episode to the dataset the moment it ends (:class:`~hcs_gym.recording.storage.DatasetWriter`).

The stored action is the command the env applied, already cast to float32 and clipped to the action
space, so replaying it reproduces the episode bit for bit. With a
:class:`~hcs_gym.recording.perturbation.Perturbation`, the applied command is the driver's intended
command plus the perturbation, and the intended command is stored in the info key
``"intended_action"`` (row 0, the reset, is NaN; :func:`~hcs_gym.recording.load` returns it as
``intended_commands``).

An episode cut short by the caller (Ctrl-C in ``hcs-gym record``) is not committed: a scripted
episode can be regenerated exactly. A person's drive ended early is saved (see the session module).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, is_dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

import hcs_gym
from hcs_gym.layout import STATE_SLICE
from hcs_gym.recording.loader import INTENDED_ACTION_INFO, load
from hcs_gym.recording.manifest import DatasetError
from hcs_gym.recording.perturbation import Perturbation, PerturbationStream
from hcs_gym.recording.schema import EpisodeMetadata, to_jsonable
from hcs_gym.recording.storage import DatasetWriter, EpisodeArrays, WriteMode

_END_REASON = "end_reason"
StepWatcher = Callable[[gym.Env, dict[str, Any], "np.ndarray | None"], None]
"""``on_step(env, info, command)``: called after a reset (``command`` None) and after every step."""


def _timestamp() -> str:
    """Now in ISO 8601 UTC, or ``SOURCE_DATE_EPOCH`` when set (reproducible builds' convention, so a
    script that regenerates recordings writes identical files)."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    moment = datetime.fromtimestamp(int(epoch), UTC) if epoch else datetime.now(UTC)
    return moment.isoformat(timespec="seconds")


class Policy(Protocol):
    """Anything with Stable-Baselines3's ``predict``."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...


@dataclass(frozen=True)
class DriverInfo:
    """Who drives, as the metadata records it (``driver``, ``driver_kind``, params, noise seed)."""

    name: str
    kind: str
    params: Mapping[str, Any] = field(default_factory=dict)
    noise_seed: int | None = None

    @classmethod
    def of(cls, policy: object, name: str, kind: str) -> DriverInfo:
        """Read ``policy.params`` (a dataclass or mapping) and ``policy.seed`` when the policy has them."""
        params = getattr(policy, "params", {})
        params = asdict(params) if is_dataclass(params) and not isinstance(params, type) else dict(params)
        seed = getattr(policy, "seed", None)
        return cls(name, kind, to_jsonable(params), None if seed is None else int(seed))


def random_road_options(seed: int, length_m: float) -> dict[str, Any]:
    """Reset options for the seeded random road ``seed`` of ``length_m`` (other settings default)."""
    return {"road": {"generator": "random_road", "seed": int(seed), "length_m": float(length_m)}}


def env_kwargs_of(env: gym.Env) -> dict[str, Any]:
    """The keyword arguments that rebuild ``env``'s configuration with ``gym.make`` (JSON)."""
    return to_jsonable(env.unwrapped.config.to_dict())


class EpisodeRun:
    """One episode of ``policy`` in ``env``, played by :meth:`step` and kept in Minari's layout.

    ``perturbation`` (with ``perturbation_key``, which selects the episode's seeded sequence) adds
    disturbances to the applied command; the intended one is kept in :attr:`intended`.
    """

    def __init__(
        self,
        env: gym.Env,
        policy: Policy,
        reset_options: Mapping[str, Any] | None = None,
        reset_seed: int | None = None,
        perturbation: Perturbation | None = None,
        perturbation_key: int = 0,
    ) -> None:
        self.env, self.policy = env, policy
        self.perturbation: PerturbationStream | None = None
        self._perturbation_spec: dict[str, Any] | None = None
        if perturbation is not None:
            self.perturbation = perturbation.stream(perturbation_key)
            self._perturbation_spec = perturbation.spec(perturbation_key)
        self._low = env.action_space.low.astype(np.float32)
        self._high = env.action_space.high.astype(np.float32)
        observation, info = env.reset(seed=reset_seed, options=dict(reset_options or {}))
        self._env_record = env.unwrapped.episode_metadata
        self._reset_seed = reset_seed
        self.observations = [observation]
        self.infos = [info]
        self.actions: list[np.ndarray] = []
        self.intended: list[np.ndarray] = []
        self.rewards: list[float] = []
        self.terminations: list[bool] = []
        self.truncations: list[bool] = []
        self.end_reason: str | None = None
        self._state: Any = None

    @property
    def reset_seed(self) -> int | None:
        """The ``seed`` passed to ``env.reset``."""
        return self._reset_seed

    @property
    def n_steps(self) -> int:
        """Steps taken so far."""
        return len(self.actions)

    @property
    def done(self) -> bool:
        """Whether the env ended the episode."""
        return self.end_reason is not None

    def step(self) -> bool:
        """Ask the policy for a command, apply it (perturbed if asked); True once the episode ended."""
        if self.done:
            raise ValueError("the episode has ended; start a new EpisodeRun")
        intended, self._state = self.policy.predict(
            self.observations[-1], self._state, np.array([self.n_steps == 0]), deterministic=True
        )
        intended = np.asarray(intended, dtype=np.float32).reshape(self._low.shape)
        applied = intended
        if self.perturbation is not None:
            applied = intended + self.perturbation.offset(self.n_steps).astype(np.float32)
        applied = np.clip(applied, self._low, self._high)  # what the env applies, stored exactly
        observation, reward, terminated, truncated, info = self.env.step(applied)
        self.actions.append(applied)
        self.intended.append(intended)
        self.observations.append(observation)
        self.rewards.append(float(reward))
        self.terminations.append(bool(terminated))
        self.truncations.append(bool(truncated))
        self.infos.append(info)
        if terminated or truncated:
            self.end_reason = str(info.get(_END_REASON, "terminated" if terminated else "truncated"))
        return self.done

    def play(self, on_step: StepWatcher | None = None) -> None:
        """Step to the episode's end; ``on_step(env, info, command)`` sees the reset (if no step was
        taken yet, ``command`` None) and every step."""
        if on_step is not None and self.n_steps == 0:
            on_step(self.env, self.infos[-1], None)
        while not self.done:
            self.step()
            if on_step is not None:
                on_step(self.env, self.infos[-1], self.actions[-1])

    def arrays(self, truncate_unfinished: bool = False) -> EpisodeArrays:
        """The episode so far; ``truncate_unfinished`` flags an unfinished one truncated at its last step."""
        truncations = np.array(self.truncations, dtype=bool)
        if truncate_unfinished and not self.done and len(truncations):
            truncations[-1] = True
        keys = [key for key in self.infos[0] if key != _END_REASON]
        infos = {key: np.array([info[key] for info in self.infos]) for key in keys}
        if self.perturbation is not None:
            nan_row = np.full((1, *self._low.shape), np.nan, dtype=np.float32)
            intended = np.array(self.intended, dtype=np.float32).reshape(-1, *self._low.shape)
            infos[INTENDED_ACTION_INFO] = np.concatenate([nan_row, intended])
        return EpisodeArrays(
            observations=np.array(self.observations, dtype=np.float32),
            actions=np.array(self.actions, dtype=np.float32).reshape(-1, *self._low.shape),
            rewards=np.array(self.rewards, dtype=np.float64),
            terminations=np.array(self.terminations, dtype=bool),
            truncations=truncations,
            infos=infos,
        )

    def metadata(
        self,
        driver: DriverInfo,
        end_reason: str | None = None,
        pace: Mapping[str, float] | None = None,
        teaching: Mapping[str, Any] | None = None,
    ) -> EpisodeMetadata:
        """The episode's :class:`EpisodeMetadata` (``end_reason`` defaults to the env's; ``pace``: how fast
        a paced drive ran, :meth:`hcs_gym.render.pace.PaceMeter.summary`; ``teaching``: a teaching
        run's record, :mod:`hcs_gym.recording.schema`)."""
        record = self._env_record
        spec = self.env.spec
        return EpisodeMetadata(
            driver=driver.name,
            driver_kind=driver.kind,
            driver_params=to_jsonable(dict(driver.params)),
            noise_seed=driver.noise_seed,
            road_spec=record["road"],
            reset_options={"speed_mps": record["start_speed_mps"]},
            reset_seed=self._reset_seed,
            initial_state={
                "state": self.observations[0][STATE_SLICE].tolist(),
                "pose": np.asarray(self.infos[0]["pose"]).tolist(),
            },
            vehicle_params=record["config"]["vehicle"],
            dt_s=float(record["dt_s"]) * int(record["config"]["action_repeat"]),
            env_id=spec.id if spec is not None else str(record["env_id"]),
            env_version=spec.version if spec is not None else None,
            env_kwargs=env_kwargs_of(self.env),
            package_version=hcs_gym.__version__,
            timestamp=_timestamp(),
            n_steps=self.n_steps,
            end_reason=end_reason if end_reason is not None else self.end_reason,
            perturbation=self._perturbation_spec,
            pace=None if pace is None else dict(pace),
            teaching=None if teaching is None else to_jsonable(dict(teaching)),
        )


def open_dataset(
    path: str | os.PathLike[str], env: gym.Env, mode: WriteMode = "create", description: str | None = None
) -> DatasetWriter:
    """A :class:`DatasetWriter` for episodes of ``env`` at ``path``."""
    return DatasetWriter(
        path,
        observation_space=env.observation_space,
        action_space=env.action_space,
        env_spec=env.spec,
        mode=mode,
        description=description,
    )


def commit(
    writer: DatasetWriter,
    run: EpisodeRun,
    driver: DriverInfo,
    end_reason: str | None = None,
    pace: Mapping[str, float] | None = None,
    teaching: Mapping[str, Any] | None = None,
) -> int:
    """Write a finished (or, with ``end_reason``, an ended-early) episode; returns its index."""
    arrays = run.arrays(truncate_unfinished=end_reason is not None)
    document = run.metadata(driver, end_reason, pace, teaching).to_json()
    return writer.append(arrays, document, seed=run.reset_seed)


def record(
    policy: Policy,
    driver: DriverInfo,
    out: str | os.PathLike[str],
    *,
    n_episodes: int,
    road_seed: int,
    road_length_m: float = 2000.0,
    mode: WriteMode = "create",
    perturbation: Perturbation | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    progress: bool = True,
    on_commit: Callable[[int, EpisodeRun], None] | None = None,
    on_step: StepWatcher | None = None,
) -> Path:
    """Record ``n_episodes`` of ``policy`` on random roads ``road_seed``, ``road_seed + 1``, … into ``out``.

    Each episode is committed when it ends; an interruption (Ctrl-C, a kill) loses at most the
    episode being driven. ``on_commit(index, run)`` is called after each commit; ``on_step(env, info,
    command)`` after each reset (``command`` None) and each step (a window showing the drive).
    """
    from tqdm.auto import tqdm

    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    env = gym.make(hcs_gym.ENV_ID, **dict(env_kwargs or {}))
    try:
        with (
            open_dataset(out, env, mode) as writer,
            tqdm(
                total=n_episodes, unit="episode", desc=f"{driver.name} → {out}", disable=not progress
            ) as bar,
        ):
            for episode in range(n_episodes):
                run = EpisodeRun(
                    env,
                    policy,
                    random_road_options(road_seed + episode, road_length_m),
                    reset_seed=road_seed + episode,
                    perturbation=perturbation,
                    perturbation_key=writer.n_episodes,  # the episode's index: a new sequence each
                )
                run.play(on_step)
                index = commit(writer, run, driver)
                bar.set_postfix(end=run.end_reason, steps=run.n_steps)
                bar.update()
                if on_commit is not None:
                    on_commit(index, run)
    finally:
        env.close()
    return Path(out)


def record_unless_complete(
    policy: Policy, driver: DriverInfo, out: str | os.PathLike[str], *, n_episodes: int, **options: Any
) -> Path:
    """``out`` as it is when it already holds ``n_episodes`` readable episodes; else :func:`record`
    (with ``options``) into it afresh - an interrupted, damaged or foreign dataset is recorded again."""
    out = Path(out)
    if out.exists():
        try:
            if len(load(out)) == n_episodes:
                return out
        except DatasetError:
            pass  # recorded again below
    mode: WriteMode = "overwrite" if out.exists() else "create"
    return record(policy, driver, out, n_episodes=n_episodes, mode=mode, **options)
