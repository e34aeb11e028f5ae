"""``train_rl``: PPO, SAC or TD3 (stable-baselines3) on HCSDriving-v0, with held-out checks and checkpoints.

The pipeline: N cars of one :class:`~agents.rl.vec_env.HCSVecEnv` (actions rescaled to [-1, 1],
``action_repeat`` physics steps per decision, same-step autoreset) -> ``VecMonitor`` (episode
returns/lengths for SB3's logs) -> ``VecNormalize`` (``"fixed"`` physical scales, ``"running"``
statistics or ``"none"``, see :mod:`agents.rl.normalization`) -> the SB3 algorithm with an MLP policy
on the CPU. The env's own reward is used (progress along the median minus the lateral penalty, at the
tuned ``lateral_penalty_mps``, one of the env's reward options); ``env_kwargs`` may set its other
options (``time_limit_s``, ``road``, ``random_road``, ``speed_mps``, ``vehicle``).

Every ``eval_every`` samples the current policy - exactly as it will be saved: normalisation, action
rescaling and action hold included (:class:`~agents.rl.policy.RLPolicy`) - drives each held-out road
once at 50 Hz (:mod:`agents.rl.held_out`); the curve (completion rate, average speed, end reasons
against samples and wall time) goes to ``evaluations.csv`` (rewritten at each check) and, at the end,
to ``evaluations.png``; every ``checkpoint_every`` samples a complete policy directory goes to
``checkpoints/<samples>/``; the final policy goes to ``out_dir`` itself (``policy.npz``, pickle-free,
:mod:`agents.rl.policy_file`; with ``save_sb3_zip`` also SB3's own ``sb3_model.zip``, with the
optimiser state and - for SAC/TD3 - the critics, to continue training). "Samples" are decisions: env
steps of the rescaled, action-repeated env summed over cars (SB3's ``num_timesteps``).
"""

from __future__ import annotations

import inspect
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.utils import LinearSchedule
from stable_baselines3.common.vec_env import VecMonitor

from agents.rl.curves import (
    CURVE_FILE,
    CURVE_PLOT,
    END_REASON_COLUMNS,
    EvalPoint,
    plot_curves,
    write_curve_csv,
)
from agents.rl.held_out import drive_roads, held_out_roads
from agents.rl.network import algorithm_class
from agents.rl.normalization import NormalizationState
from agents.rl.policy import RLPolicy
from agents.rl.policy_file import POLICY_FILE, SB3_ZIP_FILE
from agents.rl.sb3_zip import SB3_POLICY_RECORD
from agents.rl.settings import (
    DEFAULTS,
    AlgoSettings,
    check_algorithm,
    check_normalization,
)
from agents.rl.vec_env import HCSVecEnv
from hcs_gym.checks import check_non_negative_int, check_positive_int, is_integer
from hcs_gym.road import Road
from hcs_gym.simulation import EnvConfig

CHECKPOINT_DIR = "checkpoints"
DEFAULT_EVAL_ROADS = 20
DEFAULT_EVALUATIONS = 20  # eval_every defaults to timesteps / 20
EVAL_ENV_KWARGS = ("time_limit_s", "lateral_penalty_mps", "vehicle")  # the held-out check's env options
RESERVED_ENV_KWARGS = ("action_repeat", "lateral_penalty_mps", "render_mode", "autoreset_mode", "num_envs")


@dataclass(frozen=True)
class TrainingResult:
    """What :func:`train_rl` produced: the final policy (also saved in ``directory``) and its curve."""

    policy: RLPolicy
    directory: Path
    curve: list[EvalPoint]
    samples: int
    train_wall_s: float
    wall_s: float
    settings: AlgoSettings


def train_rl(
    algo: str,
    timesteps: int,
    seed: int,
    out_dir: str | os.PathLike[str],
    *,
    n_envs: int | None = None,
    action_repeat: int | None = None,
    normalize_obs: str | None = None,
    eval_roads: int | Sequence[Road] = DEFAULT_EVAL_ROADS,
    eval_every: int | None = None,
    checkpoint_every: int | None = None,
    tensorboard: bool = False,
    progress: bool = True,
    hyperparameters: Mapping[str, Any] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    torch_threads: int = 1,
    max_train_wall_s: float | None = None,
    overwrite: bool = False,
    save_sb3_zip: bool = False,
) -> TrainingResult:
    """Train ``algo`` ("ppo", "sac" or "td3") for ``timesteps`` samples and save it under ``out_dir``.

    ``n_envs``, ``action_repeat``, ``normalize_obs`` default to the algorithm's tuned settings
    (:data:`agents.rl.settings.DEFAULTS`); ``hyperparameters`` override the rest of them (fields of
    :class:`~agents.rl.settings.AlgoSettings` such as ``learning_rate``, ``net_arch``,
    ``reward_scale``, or SB3 constructor arguments such as ``gamma``, ``n_steps``, ``batch_size``).
    ``eval_roads``: the number of held-out generated 2 km roads (:func:`held_out_roads`) or the roads
    themselves; 0 disables the periodic check. ``eval_every`` defaults to ``timesteps / 20``;
    ``checkpoint_every`` to no intermediate checkpoints. ``torch_threads``: PyTorch's intra-op threads
    (1 is fastest for these small networks on a 2-core machine: the simulation and SB3's Python loop
    keep the other core busy). ``max_train_wall_s`` stops training early after that much training wall
    time (a safety net for benchmarks). ``overwrite`` allows replacing a policy already in ``out_dir``.
    ``save_sb3_zip`` also writes SB3's zip (``sb3_model.zip``: pickle, load only your own) beside the
    final policy and each checkpoint, to continue training with SB3; off by default.

    Every argument is checked before anything is trained or written: an unknown algorithm, a budget
    <= 0, a bad count, normalisation, override or env option raise ValueError.
    """
    algo = check_algorithm(algo)
    timesteps = check_positive_int(timesteps, "timesteps")
    check_non_negative_int(seed, "seed")
    settings = resolve_settings(algo, n_envs, action_repeat, normalize_obs, hyperparameters)
    if checkpoint_every is not None:
        checkpoint_every = check_positive_int(checkpoint_every, "checkpoint_every")
    torch_threads = check_positive_int(torch_threads, "torch_threads")
    if max_train_wall_s is not None and not max_train_wall_s > 0:
        raise ValueError(f"max_train_wall_s must be > 0, got {max_train_wall_s!r}")
    env_kwargs = dict(env_kwargs or {})
    reserved = sorted(set(env_kwargs) & set(RESERVED_ENV_KWARGS))
    if reserved:
        raise ValueError(
            f"env_kwargs may not set {reserved} (action_repeat is a train_rl argument, lateral_penalty_mps "
            "a hyper-parameter)"
        )
    env_kwargs.update(action_repeat=settings.action_repeat, lateral_penalty_mps=settings.lateral_penalty_mps)
    directory = Path(out_dir)
    if any((directory / name).exists() for name in (POLICY_FILE, SB3_POLICY_RECORD)) and not overwrite:
        raise ValueError(
            f"{directory} already holds a trained policy; choose another out_dir or pass overwrite"
        )
    plan = _Plan(
        algo=algo,
        timesteps=timesteps,
        seed=int(seed),
        directory=directory,
        settings=settings,
        env_kwargs=env_kwargs,
        roads=_eval_roads(eval_roads),
        eval_every=max(timesteps // DEFAULT_EVALUATIONS, 1)
        if eval_every is None
        else check_positive_int(eval_every, "eval_every"),
        checkpoint_every=checkpoint_every,
        tensorboard=bool(tensorboard),
        progress=bool(progress),
        max_train_wall_s=max_train_wall_s,
        save_sb3_zip=bool(save_sb3_zip),
    )
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(torch_threads)
    try:
        return _run(plan)
    finally:
        torch.set_num_threads(previous_threads)


@dataclass(frozen=True)
class _Plan:
    """The validated arguments of one :func:`train_rl` call."""

    algo: str
    timesteps: int
    seed: int
    directory: Path
    settings: AlgoSettings
    env_kwargs: dict[str, Any]
    roads: list[Road]
    eval_every: int
    checkpoint_every: int | None
    tensorboard: bool
    progress: bool
    max_train_wall_s: float | None
    save_sb3_zip: bool


def _run(plan: _Plan) -> TrainingResult:
    start = time.perf_counter()
    settings = plan.settings
    venv = HCSVecEnv(settings.n_envs, **plan.env_kwargs)  # ValueError for bad env options, before training
    normalization = NormalizationState.initial(settings.normalize_obs, settings.reward_scale, settings.gamma)
    env = normalization.wrap(VecMonitor(venv))
    model = _build_model(plan, env)  # seeds the networks, the sampling and the env (SB3's set_random_seed)
    plan.directory.mkdir(parents=True, exist_ok=True)
    record = {
        "algo": plan.algo,
        "env_config": EnvConfig.build(**plan.env_kwargs).to_dict(),
        "training": {"timesteps": plan.timesteps, "seed": plan.seed, "settings": settings.to_dict()},
    }
    monitor = _TrainingMonitor(plan, record, start)
    model.learn(total_timesteps=plan.timesteps, callback=monitor, tb_log_name=plan.algo)
    train_wall_s = monitor.train_wall_s()
    if plan.roads:  # the final model (updated after the last in-training check)
        monitor.evaluate()
    policy = monitor.snapshot()
    wall_s = time.perf_counter() - start
    record["training"].update(
        samples=int(model.num_timesteps),
        train_wall_s=train_wall_s,
        wall_s=wall_s,
        final_evaluation=asdict(monitor.curve[-1]) if monitor.curve else None,
    )
    monitor.save(policy, plan.directory)
    if monitor.curve:
        plot_curves({plan.algo.upper(): monitor.curve}, plan.directory / CURVE_PLOT)
    env.close()
    return TrainingResult(
        policy, plan.directory, monitor.curve, int(model.num_timesteps), train_wall_s, wall_s, settings
    )


def resolve_settings(
    algo: str,
    n_envs: int | None = None,
    action_repeat: int | None = None,
    normalize_obs: str | None = None,
    hyperparameters: Mapping[str, Any] | None = None,
) -> AlgoSettings:
    """The settings :func:`train_rl` trains ``algo`` with: its tuned defaults with the caller's choices
    (ValueError for unknown or bad ones)."""
    own_fields = set(AlgoSettings.__dataclass_fields__) - {"algo_kwargs"}  # policy_kwargs is one of them
    overrides = dict(hyperparameters or {})
    fields = {k: overrides.pop(k) for k in list(overrides) if k in own_fields}
    if normalize_obs is not None:
        check_normalization(normalize_obs)
    arguments = {"n_envs": n_envs, "action_repeat": action_repeat, "normalize_obs": normalize_obs}
    fields.update({k: v for k, v in arguments.items() if v is not None})
    _check_algo_kwargs(algo, overrides)
    return DEFAULTS[algo].with_overrides(**fields, algo_kwargs=overrides)


def _check_algo_kwargs(algo: str, kwargs: Mapping[str, Any]) -> None:
    """ValueError for keywords the SB3 class does not take or train_rl sets itself."""
    allowed = set(inspect.signature(algorithm_class(algo).__init__).parameters)
    managed = {"self", "policy", "env", "learning_rate", "policy_kwargs", "seed", "device", "tensorboard_log"}
    managed |= {"action_noise", "verbose"}  # AlgoSettings.action_noise_std; train_rl's own progress
    bad = sorted(set(kwargs) - (allowed - managed))
    if bad:
        raise ValueError(
            f"unknown or train_rl-managed hyper-parameter(s) {bad} for {algo.upper()}; "
            f"settings fields: {sorted(set(AlgoSettings.__dataclass_fields__) - {'algo_kwargs'})}"
        )


def _eval_roads(eval_roads: int | Sequence[Road]) -> list[Road]:
    if is_integer(eval_roads):
        if eval_roads < 0:
            raise ValueError(f"eval_roads must be >= 0 or a list of roads, got {eval_roads}")
        return held_out_roads(eval_roads)
    roads = list(eval_roads)
    if not all(isinstance(road, Road) for road in roads):
        raise ValueError("eval_roads must be a number of held-out roads or a sequence of hcs_gym.road.Road")
    return roads


def _build_model(plan: _Plan, env: Any) -> Any:
    settings = plan.settings
    learning_rate = (
        LinearSchedule(settings.learning_rate, 0.0, 1.0) if settings.linear_decay else settings.learning_rate
    )
    noise = settings.action_noise_std
    extra = {} if noise is None else {"action_noise": NormalActionNoise(np.zeros(2), np.full(2, noise))}
    return algorithm_class(plan.algo)(
        "MlpPolicy",
        env,
        learning_rate=learning_rate,
        policy_kwargs={"net_arch": list(settings.net_arch), **settings.policy_kwargs},
        seed=plan.seed,
        device="cpu",
        verbose=0,
        tensorboard_log=str(plan.directory / "tensorboard") if plan.tensorboard else None,
        **settings.algo_kwargs,
        **extra,
    )


class _TrainingMonitor(BaseCallback):
    """SB3 callback: progress bar, periodic held-out check, checkpoints, training wall time."""

    def __init__(self, plan: _Plan, record: dict[str, Any], start: float) -> None:
        super().__init__()
        self.plan = plan
        self.record = record
        self.start = start
        self.curve: list[EvalPoint] = []
        self._pause_s = 0.0  # time spent evaluating and checkpointing
        self._learn_start = start
        self._next_eval = plan.eval_every
        self._next_checkpoint = plan.checkpoint_every
        self._bar: Any = None

    def train_wall_s(self) -> float:
        return time.perf_counter() - self._learn_start - self._pause_s

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        self._learn_start = time.perf_counter()
        self._bar = tqdm(
            total=self.locals["total_timesteps"],
            unit="step",
            desc=self.plan.algo,
            disable=not self.plan.progress,
        )

    def _on_step(self) -> bool:
        self._bar.update(self.training_env.num_envs)
        samples = self.num_timesteps
        if self.plan.roads and self._next_eval <= samples < self.plan.timesteps:
            self.evaluate()
            self._next_eval = _next_multiple(samples, self.plan.eval_every)
        if self._next_checkpoint is not None and samples >= self._next_checkpoint:
            paused = time.perf_counter()
            self.save(self.snapshot(), self.plan.directory / CHECKPOINT_DIR / f"{samples:010d}")
            self._pause_s += time.perf_counter() - paused
            self._next_checkpoint = _next_multiple(samples, self.plan.checkpoint_every)
        limit = self.plan.max_train_wall_s
        return limit is None or self.train_wall_s() < limit

    def _on_training_end(self) -> None:
        self._bar.close()

    def save(self, policy: RLPolicy, directory: Path) -> None:
        """Write ``policy`` (with the training record) to ``directory``, and SB3's zip if asked for."""
        policy.save(directory, self.record)
        if self.plan.save_sb3_zip:
            self.model.save(directory / SB3_ZIP_FILE)

    def snapshot(self) -> RLPolicy:
        """The current model as the policy it will be saved as (normalisation statistics copied)."""
        settings = self.plan.settings
        normalization = NormalizationState.of(self.model.get_vec_normalize_env(), settings.normalize_obs)
        return RLPolicy(self.model, normalization, settings.action_repeat, self.record)

    def evaluate(self) -> EvalPoint:
        """Drive the held-out roads with the current policy; append to the curve and its files."""
        paused = time.perf_counter()
        train_wall_s = self.train_wall_s()
        env_options = {k: v for k, v in self.plan.env_kwargs.items() if k in EVAL_ENV_KWARGS}
        scores = drive_roads(self.snapshot(), self.plan.roads, env_kwargs=env_options)
        counts = scores.end_counts()
        point = EvalPoint(
            samples=int(self.num_timesteps),
            train_wall_s=train_wall_s,
            wall_s=paused - self.start,
            completion_rate=scores.completion_rate,
            average_speed_mps=scores.average_speed,
            **{reason: counts.get(reason, 0) for reason in END_REASON_COLUMNS},
        )
        self.curve.append(point)
        write_curve_csv(self.curve, self.plan.directory / CURVE_FILE)
        self.logger.record("eval/completion_rate", point.completion_rate)
        self.logger.record("eval/average_speed_mps", point.average_speed_mps)
        if self._bar is not None:
            self._bar.set_postfix(
                completed=f"{point.completion_rate:.0%}", speed=f"{point.average_speed_mps:.1f}"
            )
        self._pause_s += time.perf_counter() - paused
        return point


def _next_multiple(samples: int, every: int) -> int:
    """The first multiple of ``every`` above ``samples``."""
    return (samples // every + 1) * every
