"""The policies of a comparison: scripted drivers, their HCS and BC models, RL baselines - trained, cached
or loaded - each with what its training cost.

An :class:`Entry` is one policy with one seed: for a scripted preset the motor-noise seed, for a learned
model its training seed (``random_state`` / SB3's seed). Training cost: ``train_wall_s`` is the fit
alone (HCS, BC: the network's training; RL: ``train_rl``'s training wall time, its held-out checks
excluded; 0 for the scripted drivers), ``samples`` what the learner consumed in its own unit (HCS,
BC: demonstration pairs of 20 ms steps, those held out for early stopping included; RL: SB3
samples, one decision of ``action_repeat`` physics steps each) and ``experience_s`` the driving
time those samples cover.

Models trained here are cached under ``<out>/models/<budget>/`` (``hcs-<driver>-seed<k>.npz``,
``bc-<driver>-seed<k>.npz``, ``<algo>-<timesteps>-seed<k>/``) and demonstrations recorded for a
budget under ``<out>/demonstrations/<budget>/``; a later run with the same budget loads a cached model
instead of training if it has the settings the recipe and budget ask for now (HCS: representation,
network, deadband; BC: representation and parameters; RL: ``train_rl``'s settings), else trains it
again - a change of the training data alone is not detected (``retrain``).
Models given by the caller replace training for their driver (HCS, BC) or algorithm (RL).
The HCS and BC models train as independent jobs (:mod:`agents.compare.jobs`: here, or as Ray tasks
that cache the models they train - so on a cluster ``<out>`` must be on a file system every node
sees); the RL baselines train one after the other in this process (each runs its own vector envs).
"""

from __future__ import annotations

import functools
import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents.compare.budget import Budget
from agents.compare.jobs import Runner, in_process
from agents.compare.recipes import check_preset, demonstrations, preset_agent, shipped_demonstrations
from agents.imitation.bc import BCAgent
from agents.imitation.hcs import HCSAgent
from agents.scripted import preset
from hcs_gym.layout import DT_S

IMITATION_KINDS = ("hcs", "bc")
_SETTINGS_OPTIONS = ("n_envs", "action_repeat", "normalize_obs", "hyperparameters")
"""The keyword arguments of :func:`agents.rl.train_rl` that choose its settings."""
KIND_NAMES = {"scripted": "scripted", "hcs": "HCS", "bc": "BC", "ppo": "PPO", "sac": "SAC", "td3": "TD3"}
ModelSource = str | os.PathLike[str] | Any
"""A model file / policy directory, or an already loaded model."""


@dataclass(frozen=True, eq=False)
class Entry:
    """One policy of the comparison (module docstring). ``driver`` is the preset it is or imitates
    ("" for RL); ``origin`` says where it came from: "preset", "trained", "cached" or the file given."""

    kind: str
    driver: str
    seed: int
    policy: Any
    train_wall_s: float
    samples: int
    sample_s: float
    origin: str

    @property
    def name(self) -> str:
        """The policy without its seed, e.g. ``stan (scripted)``, ``HCS stan``, ``PPO``."""
        if self.kind == "scripted":
            return f"{self.driver} (scripted)"
        return f"{KIND_NAMES[self.kind]} {self.driver}".strip()

    @property
    def label(self) -> str:
        """The policy and its seed, unique in a comparison."""
        return f"{self.name} seed {self.seed}"

    @property
    def experience_s(self) -> float:
        """Driving time covered by the training samples, s."""
        return self.samples * self.sample_s


@dataclass(frozen=True)
class ModelCache:
    """Where a comparison keeps what it trained (module docstring)."""

    root: Path
    budget: str

    def model(self, kind: str, driver: str, seed: int) -> Path:
        """The file of an imitation model (``kind`` "hcs" or "bc")."""
        return self.root / "models" / self.budget / f"{kind}-{driver}-seed{seed}.npz"

    def rl(self, algo: str, timesteps: int, seed: int) -> Path:
        """The policy directory of an RL baseline trained for ``timesteps`` samples."""
        return self.root / "models" / self.budget / f"{algo}-{timesteps}-seed{seed}"

    def demonstrations(self, driver: str) -> Path:
        return self.root / "demonstrations" / self.budget / f"{driver}-perturbed"


def scripted_entries(presets: Sequence[str], seeds: Sequence[int]) -> list[Entry]:
    """Each preset with each motor-noise seed; no training."""
    return [
        Entry("scripted", name, seed, preset(check_preset(name), seed=seed), 0.0, 0, DT_S, "preset")
        for name in presets
        for seed in seeds
    ]


# -- models given by the caller ------------------------------------------------------------------------
def _split_driver(spec: ModelSource) -> tuple[str | None, ModelSource]:
    """``"DRIVER=PATH"`` -> (driver, path); anything else -> (None, spec)."""
    if isinstance(spec, str) and "=" in spec and not Path(spec).exists():
        driver, _, path = spec.partition("=")
        return driver, path
    return None, spec


def given_imitation_models(
    kind: str, specs: Sequence[ModelSource], presets: Sequence[str]
) -> dict[str, list[Entry]]:
    """driver -> the HCS or BC models given as ``DRIVER=PATH``, ``PATH`` (the driver it was trained on)
    or loaded agents; ValueError for a file that does not load, a model of another kind, or a driver
    that is not compared."""
    loader: Callable[[Any], Any] = HCSAgent.load if kind == "hcs" else BCAgent.load
    model_class = HCSAgent if kind == "hcs" else BCAgent
    found: dict[str, list[Entry]] = {}
    for spec in specs:
        driver, source = _split_driver(spec)
        if isinstance(source, str | os.PathLike):
            model, origin = loader(source), str(source)
        elif isinstance(source, model_class):
            model, origin = source, f"given {model_class.__name__}"
        else:
            raise ValueError(
                f"a {KIND_NAMES[kind]} model must be a file or a {model_class.__name__}, got {source!r}"
            )
        training = getattr(model, "training_", None) or {}
        drivers = training.get("drivers") or []
        if driver is None:
            if len(drivers) != 1:
                raise ValueError(
                    f"{origin}: trained on drivers {drivers}; name the one it imitates as DRIVER=PATH"
                )
            driver = drivers[0]
        if driver not in presets:
            raise ValueError(f"{origin}: driver {driver!r} is not among the compared presets {list(presets)}")
        seed = model.random_state if isinstance(model.random_state, int) else len(found.get(driver, []))
        found.setdefault(driver, []).append(_imitation_entry(kind, driver, seed, model, origin))
    return found


def given_rl_models(algo: str, specs: Sequence[ModelSource], trust_pickle: bool = False) -> list[Entry]:
    """The RL policies given for ``algo`` (policy files or directories, or loaded
    :class:`agents.rl.RLPolicy`); ValueError for one that does not load, whose spaces do not match
    HCSDriving-v0, that holds another algorithm, or an SB3 zip without ``trust_pickle``
    (:func:`agents.rl.load_rl_policy`)."""
    from agents.rl import RLPolicy, load_rl_policy

    entries = []
    for spec in specs:
        policy = load_rl_policy(spec, trust_pickle) if isinstance(spec, str | os.PathLike) else spec
        if not isinstance(policy, RLPolicy):
            raise ValueError(
                f"an {algo.upper()} model must be a policy file or directory or an RLPolicy, got {spec!r}"
            )
        found = policy.metadata.get("algo")
        if found != algo:
            raise ValueError(f"{spec}: holds a {str(found).upper()} policy, given as {algo.upper()}")
        entries.append(_rl_entry(algo, policy, str(spec) if isinstance(spec, str | os.PathLike) else "given"))
    return entries


# -- entries of trained or loaded models -----------------------------------------------------------------
def _imitation_entry(kind: str, driver: str, seed: int, model: Any, origin: str) -> Entry:
    training = getattr(model, "training_", None) or {}
    wall = training.get("fit_wall_s")
    return Entry(
        kind,
        driver,
        seed,
        model,
        math.nan if wall is None else float(wall),
        int(training.get("n_samples", 0)) + int(training.get("n_validation_samples") or 0),
        DT_S,
        origin,
    )


def _rl_entry(algo: str, policy: Any, origin: str, seed: int | None = None) -> Entry:
    training = policy.metadata.get("training", {})
    wall = training.get("train_wall_s")
    return Entry(
        algo,
        "",
        int(training.get("seed", 0) if seed is None else seed),
        policy,
        math.nan if wall is None else float(wall),
        int(training.get("samples", 0)),
        DT_S * policy.action_repeat,
        origin,
    )


def _fit_timed(model: Any, episodes: Sequence[Path]) -> None:
    """Fit and keep the fit's wall time in the model's training summary (saved with it)."""
    start = time.perf_counter()
    model.fit(episodes)
    model.training_["fit_wall_s"] = time.perf_counter() - start


def training_data(driver: str, budget: Budget, cache: ModelCache, progress: bool) -> list[Path]:
    """The datasets ``driver``'s HCS and BC models train on: the recipe's shipped demonstrations, or
    the budget's perturbed demonstrations, recorded once into the cache."""
    if budget.demonstration_episodes is None:
        return shipped_demonstrations(driver)
    return [
        demonstrations(
            driver,
            cache.demonstrations(driver),
            budget.demonstration_episodes,
            budget.demonstration_road_m,
            progress,
        )
    ]


def _hcs_settings(agent: HCSAgent) -> tuple[Any, ...]:
    """What a preset's recipe sets in an HCS model: representation, network and deadband settings."""
    params = {k: v for k, v in agent.regressor_params().items() if k not in ("verbose", "n_jobs")}
    return agent.representation, params, agent.steer_deadband_rad


def hcs_entry(
    driver: str, seed: int, budget: Budget, cache: ModelCache, retrain: bool, progress: bool
) -> Entry:
    """``driver``'s HCS model of ``seed`` by the preset's recipe (:func:`agents.compare.recipes.preset_agent`,
    the budget's hidden units and candidates): cached - if the cached model has the recipe's settings
    (representation, network, deadband; else it is stale and retrained) - or trained on
    :func:`training_data` and cached."""
    path = cache.model("hcs", driver, seed)
    overrides: dict[str, Any] = {"n_candidates": budget.hcs_candidates, "verbose": progress}
    if budget.hcs_hidden_units is not None:
        overrides["max_hidden_units"] = budget.hcs_hidden_units
    agent = preset_agent(driver, seed, **overrides)
    if path.exists() and not retrain:
        cached = HCSAgent.load(path)
        if _hcs_settings(cached) == _hcs_settings(agent):
            return _imitation_entry("hcs", driver, seed, cached, "cached")
    demos = training_data(driver, budget, cache, progress)
    _fit_timed(agent, demos)
    path.parent.mkdir(parents=True, exist_ok=True)
    agent.save(path)
    return _imitation_entry("hcs", driver, seed, agent, "trained")


def bc_entry(
    driver: str, seed: int, matched: Any, budget: Budget, cache: ModelCache, retrain: bool, progress: bool
) -> Entry:
    """``driver``'s BC model of ``seed``, sized after the HCS model ``matched`` (its representation and
    weight count): cached - if the cached model has these settings (else it is stale and retrained) -
    or trained on the same :func:`training_data` and cached."""
    path = cache.model("bc", driver, seed)
    agent = BCAgent.matching(matched, max_epochs=budget.bc_max_epochs, random_state=seed, verbose=progress)
    if path.exists() and not retrain:
        cached = BCAgent.load(path)
        if (cached.representation, cached.get_params()) == (agent.representation, agent.get_params()):
            return _imitation_entry("bc", driver, seed, cached, "cached")
    demos = training_data(driver, budget, cache, progress)
    _fit_timed(agent, demos)
    path.parent.mkdir(parents=True, exist_ok=True)
    agent.save(path)
    return _imitation_entry("bc", driver, seed, agent, "trained")


def rl_entry(algo: str, seed: int, budget: Budget, cache: ModelCache, retrain: bool, progress: bool) -> Entry:
    """``algo`` trained with ``seed`` for the budget's samples (:func:`agents.rl.train_rl`), or cached -
    if the cached policy was trained with the settings ``train_rl`` would use now (else it is stale and
    retrained)."""
    from agents.rl import load_rl_policy, train_rl
    from agents.rl.policy_file import POLICY_FILE
    from agents.rl.training import resolve_settings

    directory = cache.rl(algo, budget.timesteps(algo), seed)
    options = dict(budget.rl_options.get(algo, {}))
    if (directory / POLICY_FILE).exists() and not retrain:
        cached = load_rl_policy(directory)
        chosen = {k: v for k, v in options.items() if k in _SETTINGS_OPTIONS}
        expected = json.loads(json.dumps(resolve_settings(algo, **chosen).to_dict()))
        if cached.metadata.get("training", {}).get("settings") == expected:
            return _rl_entry(algo, cached, "cached", seed)
    result = train_rl(
        algo,
        budget.timesteps(algo),
        seed,
        directory,
        eval_roads=budget.rl_eval_roads,
        progress=progress,
        overwrite=True,
        **options,
    )
    return _rl_entry(algo, result.policy, "trained", seed)


def _hcs_job(job: tuple[str, int], budget: Budget, cache: ModelCache, retrain: bool, progress: bool) -> Entry:
    return hcs_entry(*job, budget, cache, retrain, progress)


def _bc_job(
    job: tuple[str, int, Any], budget: Budget, cache: ModelCache, retrain: bool, progress: bool
) -> Entry:
    return bc_entry(*job, budget, cache, retrain, progress)


def imitation_entries(
    presets: Sequence[str],
    seeds: Sequence[int],
    budget: Budget,
    cache: ModelCache,
    given: Mapping[str, Mapping[str, list[Entry]]],
    retrain: bool = False,
    progress: bool = True,
    run: Runner | None = None,
) -> list[Entry]:
    """Per preset its HCS models then its BC models: the given ones (``given[kind][driver]``), else one
    per seed, trained or cached. A BC model is sized after the HCS model of its seed (else the
    driver's first). The HCS models of every driver and seed are one batch of independent jobs
    through ``run`` (:mod:`agents.compare.jobs`; default in this process), the BC models a second;
    the training data are recorded before, here, once per driver."""
    run = run or in_process(False)
    given_hcs, given_bc = given.get("hcs", {}), given.get("bc", {})
    for driver in presets:
        if not (given_hcs.get(driver) and given_bc.get(driver)):
            training_data(driver, budget, cache, progress)
    settings = {"budget": budget, "cache": cache, "retrain": retrain, "progress": progress}
    jobs = [(driver, seed) for driver in presets if not given_hcs.get(driver) for seed in seeds]
    trained = iter(run(functools.partial(_hcs_job, **settings), jobs, "HCS models"))
    hcs = {driver: list(given_hcs.get(driver, [])) or [next(trained) for _ in seeds] for driver in presets}
    bc_jobs = []
    for driver in presets:
        by_seed = {entry.seed: entry.policy for entry in hcs[driver]}
        if not given_bc.get(driver):
            bc_jobs += [(driver, seed, by_seed.get(seed, hcs[driver][0].policy)) for seed in seeds]
    trained = iter(run(functools.partial(_bc_job, **settings), bc_jobs, "BC models"))
    bc = {driver: list(given_bc.get(driver, [])) or [next(trained) for _ in seeds] for driver in presets}
    return [entry for driver in presets for entry in hcs[driver] + bc[driver]]


def rl_entries(
    algos: Sequence[str],
    seeds: Sequence[int],
    budget: Budget,
    cache: ModelCache,
    given: Mapping[str, list[Entry]],
    retrain: bool = False,
    progress: bool = True,
) -> list[Entry]:
    """Per algorithm the given policies (``given[algo]``), else one per seed, trained or cached; one
    algorithm after the other (never two at once on the machine)."""
    entries: list[Entry] = []
    for algo in algos:
        entries += list(given.get(algo, [])) or [
            rl_entry(algo, seed, budget, cache, retrain, progress) for seed in seeds
        ]
    return entries
