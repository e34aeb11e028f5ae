"""The API cases of ``robustness.py``: each bad input as data, called in-process.

A :class:`Case` names its category, the function or command it feeds, the bad input, what the
documentation says should happen (``REFUSE``: a ValueError / exit 2 naming the thing and what is
wrong; ``ACCEPT``: the input is valid or documented to be handled, checked by ``accept_check``), the
words a clear message holds (one of ``names`` - the option, argument or file - and one of
``problems`` - what is wrong), and the files it must leave alone (``guard``, except the names in
``may_change``; ``absent``: outputs a refused command must not leave behind). The command-line cases
are in ``robustness_cli.py``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import robustness_fixtures as fx_
from robustness_fixtures import Fixtures

REFUSE = "refuse"
ACCEPT = "accept"
NUMBER_WORDS = (
    "must",
    "invalid",
    "expected",
    "finite",
    "positive",
    "integer",
    "number",
    "range",
    ">",
    "<",
    "the dataset has",
)
"""Words of a message that says what is wrong with a value."""
FILE_WORDS = (
    "damaged",
    "not a",
    "unreadable",
    "cannot",
    "missing",
    "no such",
    "invalid",
    "truncated",
    "corrupt",
)
"""Words of a message that says what is wrong with a file."""


@dataclass(frozen=True)
class Case:
    """One bad input and what should happen to it (module docstring)."""

    category: str
    target: str
    bad_input: str
    expected: str = REFUSE
    names: tuple[str, ...] = ()
    problems: tuple[str, ...] = NUMBER_WORDS
    call: Callable[[], Any] | None = None
    argv: tuple[str, ...] | None = None
    accept_check: Callable[[Any], str | None] | None = None
    guard: tuple[Path, ...] = ()
    may_change: tuple[str, ...] = ()
    absent: tuple[Path, ...] = ()
    marker: Path | None = None
    needs_command: str | None = None
    timeout_s: float = 45.0


def _env(**kwargs: Any) -> Any:
    import gymnasium as gym

    import hcs_gym

    return gym.make(hcs_gym.ENV_ID, random_road={"length_m": fx_.ROAD_LENGTH_M}, **kwargs)


def _step(action: Any, reset: bool = True) -> Callable[[], Any]:
    def call() -> Any:
        env = _env()
        if reset:
            env.reset(seed=0)
        return env.step(action)

    return call


def _clipped(result: Any) -> str | None:
    return None if result[4].get("action_clipped") else "the step did not report action_clipped"


def _finite_step(result: Any) -> str | None:
    return (
        None if np.isfinite(result[0]).all() and np.isfinite(result[1]) else "non-finite observation/reward"
    )


def _step_after_end() -> Any:
    env = _env()
    env.reset(seed=0)
    for _ in range(20_000):
        _, _, terminated, truncated, _ = env.step(np.array([0.3, 4000.0], dtype=np.float32))
        if terminated or truncated:
            return env.step(np.zeros(2, dtype=np.float32))
    raise AssertionError("no episode end in 20,000 steps")


def action_cases() -> list[Case]:
    """Bad actions of HCSDriving-v0's step and of the vector env's."""
    target = "HCSDriving-v0 step"
    refuse = [
        ("[nan, 0]", [np.nan, 0.0], ("nan", "finite")),
        ("[0, inf]", [0.0, np.inf], ("inf", "finite")),
        ("[-inf, 0]", [-np.inf, 0.0], ("inf", "finite")),
        ("[1e39, 0] (overflows float32)", [1e39, 0.0], ("inf", "finite", "float32", "overflow")),
        ("shape (3,)", [0.0, 0.0, 0.0], ("shape",)),
        ("scalar 0.5", 0.5, ("shape",)),
        ("shape (1, 2)", [[0.0, 0.0]], ("shape",)),
        ("shape (2, 2)", np.zeros((2, 2)), ("shape",)),
        ("empty []", [], ("shape",)),
        ("strings ['a', 'b']", ["a", "b"], ("number", "float", "string", "convert")),
        ("None", None, ("none", "number", "float", "shape")),
        ("complex [1+2j, 0]", np.array([1 + 2j, 0]), ("complex",)),
        ("boolean [True, False]", np.array([True, False]), ("bool",)),
        ("object array [object(), 1]", np.array([object(), 1], dtype=object), ("number", "float", "object")),
        ("dict {'steer': 0}", {"steer": 0.0}, ("shape", "number", "dict", "array")),
    ]
    cases = [
        Case("actions", target, text, names=("action",), problems=words, call=_step(value))
        for text, value, words in refuse
    ]
    cases += [
        Case(
            "actions",
            target,
            "[1e30, 1e30] (finite, beyond the limits)",
            ACCEPT,
            call=_step([1e30, 1e30]),
            accept_check=_clipped,
        ),
        Case(
            "actions",
            target,
            "int array [0, 1000]",
            ACCEPT,
            call=_step(np.array([0, 1000])),
            accept_check=_finite_step,
        ),
        Case(
            "actions",
            target,
            "step before reset",
            names=("reset",),
            problems=("before", "call", "first", "must"),
            call=_step([0.0, 0.0], reset=False),
        ),
        Case(
            "actions",
            target,
            "step after the episode ended (documented: physics go on)",
            ACCEPT,
            call=_step_after_end,
            accept_check=_finite_step,
        ),
    ]
    for text, actions, words in (
        ("shape (2, 3)", np.zeros((2, 3)), ("shape",)),
        ("NaN in car 1", np.array([[0.0, 0.0], [np.nan, 0.0]]), ("nan", "finite")),
        ("complex actions", np.zeros((2, 2), dtype=complex) + 1j, ("complex",)),
    ):
        cases.append(
            Case(
                "actions",
                "HCSDrivingVectorEnv step",
                text,
                names=("action",),
                problems=words,
                call=_vector_step(actions),
            )
        )
    cases.append(
        Case(
            "actions",
            "HCSDrivingVectorEnv step",
            "step before reset",
            names=("reset",),
            problems=("before", "call", "first", "must"),
            call=_vector_step(np.zeros((2, 2)), reset=False),
        )
    )
    return cases


def _vector_step(actions: np.ndarray, reset: bool = True) -> Callable[[], Any]:
    def call() -> Any:
        from hcs_gym.vector_env import HCSDrivingVectorEnv

        env = HCSDrivingVectorEnv(2, random_road={"length_m": fx_.ROAD_LENGTH_M})
        if reset:
            env.reset(seed=0)
        return env.step(actions)

    return call


def _reset(seed: Any = 0, options: Any = None) -> Callable[[], Any]:
    return lambda: _env().reset(seed=seed, options=options)


def reset_cases() -> list[Case]:
    """Bad ``reset`` options and seeds."""
    target = "HCSDriving-v0 reset"
    options = [
        ("options=[1, 2]", [1, 2], ("options",), ("dict", "mapping", "object", "must", "list")),
        ("options='road'", "road", ("options",), ("dict", "mapping", "object", "must", "str")),
        ("options=5", 5, ("options",), ("dict", "mapping", "object", "must", "int")),
        ("options={'bogus': 1}", {"bogus": 1}, ("bogus",), ("unknown", "not", "accepted")),
        ("speed_mps=True", {"speed_mps": True}, ("speed_mps",), ("bool", "number", "must")),
        ("speed_mps=nan", {"speed_mps": np.nan}, ("speed_mps", "speed"), (*NUMBER_WORDS, "nan")),
        ("speed_mps=-1", {"speed_mps": -1.0}, ("speed_mps", "speed"), NUMBER_WORDS),
        ("speed_mps=1e9", {"speed_mps": 1e9}, ("speed_mps", "speed"), (*NUMBER_WORDS, "top speed")),
        ("speed_mps='fast'", {"speed_mps": "fast"}, ("speed_mps", "speed"), (*NUMBER_WORDS, "str")),
        ("speed_mps=[20]", {"speed_mps": [20.0]}, ("speed_mps", "speed"), (*NUMBER_WORDS, "list")),
        ("road=5", {"road": 5}, ("road",), ("must", "int", "spec", "generator", "unknown")),
        (
            "road='no-such-road'",
            {"road": "no-such-road"},
            ("road", "no-such-road"),
            ("unknown", "not", "no "),
        ),
        (
            "road={'generator': 'nope'}",
            {"road": {"generator": "nope"}},
            ("nope", "generator"),
            ("unknown", "not"),
        ),
        (
            "s_curve radius_m=-1",
            {"road": {"generator": "s_curve", "radius_m": -1}},
            ("radius",),
            NUMBER_WORDS,
        ),
        (
            "s_curve radius_m=1e12",
            {"road": {"generator": "s_curve", "radius_m": 1e12}},
            ("radius", "length", "road"),
            (*NUMBER_WORDS, "long", "large"),
        ),
    ]
    cases = [
        Case("reset options", target, text, names=n, problems=p, call=_reset(options=o))
        for text, o, n, p in options
    ]
    for text, seed in (("seed=-1", -1), ("seed=1.5", 1.5), ("seed='a'", "a"), ("seed=2**80", 2**80)):
        cases.append(
            Case(
                "reset options",
                target,
                text,
                names=("seed",),
                problems=(*NUMBER_WORDS, "negative", "int"),
                call=_reset(seed=seed),
            )
        )
    return cases


def env_option_cases() -> list[Case]:
    """Bad constructor arguments of HCSDriving-v0, its vector env and the SB3 VecEnv."""
    import gymnasium as gym

    import hcs_gym

    def make(**kwargs: Any) -> Callable[[], Any]:
        return lambda: gym.make(hcs_gym.ENV_ID, **kwargs).reset(seed=0)

    bad = [
        ("speed_mps=True", {"speed_mps": True}, ("speed_mps",)),
        ("speed_mps='fast'", {"speed_mps": "fast"}, ("speed_mps",)),
        ("speed_mps=nan", {"speed_mps": np.nan}, ("speed_mps",)),
        ("speed_mps=-1", {"speed_mps": -1.0}, ("speed_mps",)),
        ("action_repeat=0", {"action_repeat": 0}, ("action_repeat",)),
        ("action_repeat=2.5", {"action_repeat": 2.5}, ("action_repeat",)),
        ("action_repeat=True", {"action_repeat": True}, ("action_repeat",)),
        ("action_repeat=10**9", {"action_repeat": 10**9}, ("action_repeat",)),
        ("time_limit_s=0", {"time_limit_s": 0.0}, ("time_limit_s",)),
        ("time_limit_s=nan", {"time_limit_s": np.nan}, ("time_limit_s",)),
        ("time_limit_s=1e300", {"time_limit_s": 1e300}, ("time_limit_s",)),
        ("lateral_penalty_mps=nan", {"lateral_penalty_mps": np.nan}, ("lateral_penalty_mps",)),
        ("vehicle={'bogus': 1}", {"vehicle": {"bogus": 1}}, ("bogus", "vehicle")),
        ("vehicle mass_kg=-1", {"vehicle": {"mass_kg": -1.0}}, ("mass_kg",)),
        ("vehicle='car'", {"vehicle": "car"}, ("vehicle",)),
        ("random_road length_m=1e12", {"random_road": {"length_m": 1e12}}, ("length_m", "length")),
        ("random_road width_m=0", {"random_road": {"width_m": 0.0}}, ("width_m",)),
        ("random_road=[1, 2]", {"random_road": [1, 2]}, ("random_road",)),
        ("render_mode='bogus'", {"render_mode": "bogus"}, ("render_mode",)),
        ("road=5", {"road": 5}, ("road",)),
        ("road='this:Foo-v0' (imports a module)", {"road": "this:Foo-v0"}, ("this:Foo-v0", "road")),
    ]
    words = (*NUMBER_WORDS, "unknown", "not", "bool", "str", "unexpected", "needs about", "at most")
    cases = [
        Case("env options", "gym.make HCSDriving-v0", t, names=n, problems=words, call=make(**k))
        for t, k, n in bad
    ]

    def vector(n: Any) -> Callable[[], Any]:
        from hcs_gym.vector_env import HCSDrivingVectorEnv

        return lambda: HCSDrivingVectorEnv(n)

    def sb3(n: Any) -> Callable[[], Any]:
        from agents.rl.vec_env import HCSVecEnv

        return lambda: HCSVecEnv(n)

    for text, n in (
        ("num_envs=10**9", 10**9),
        ("num_envs=0", 0),
        ("num_envs=-1", -1),
        ("num_envs=2.5", 2.5),
        ("num_envs=True", True),
        ("num_envs='4'", "4"),
    ):
        cases.append(
            Case(
                "env options",
                "HCSDrivingVectorEnv",
                text,
                names=("num_envs",),
                problems=words,
                call=vector(n),
            )
        )
    cases.append(
        Case(
            "env options",
            "agents.rl HCSVecEnv",
            "num_envs=10**9",
            names=("num_envs",),
            problems=words,
            call=sb3(10**9),
        )
    )
    cases.append(
        Case(
            "env options",
            "gym.make_vec HCSDriving-v0",
            "num_envs=10**9",
            names=("num_envs",),
            problems=words,
            call=lambda: gym.make_vec(
                hcs_gym.ENV_ID, num_envs=10**9, vectorization_mode="vector_entry_point"
            ),
        )
    )
    return cases


def _spec(**changes: Any) -> dict[str, Any]:
    spec = {
        "format_version": 1,
        "width_m": 8.0,
        "start_pose": [0.0, 0.0, 0.0],
        "segments": [[200.0, 0.0], [100.0, 0.01]],
    }
    spec.update(changes)
    return spec


def road_cases() -> list[Case]:
    """Bad road specs, given to ``Road.from_spec`` and to the env (``road=`` and reset options)."""
    from hcs_gym.road import Road

    bad = [
        (
            "a 1e12 m arc",
            _spec(segments=[[1e12, 0.001]]),
            ("length", "segment", "arc"),
            (*NUMBER_WORDS, "long", "large", "at most"),
        ),
        (
            "a 1e12 m straight",
            _spec(segments=[[1e12, 0.0]]),
            ("length", "segment"),
            (*NUMBER_WORDS, "long", "large", "at most"),
        ),
        (
            "segment length nan",
            _spec(segments=[[float("nan"), 0.0], [200.0, 0.0]]),
            ("length", "segment"),
            (*NUMBER_WORDS, "nan"),
        ),
        (
            "segment length -5",
            _spec(segments=[[-5.0, 0.0], [200.0, 0.0]]),
            ("length", "segment"),
            (*NUMBER_WORDS, "negative"),
        ),
        ("segment length inf", _spec(segments=[[float("inf"), 0.0]]), ("length", "segment"), NUMBER_WORDS),
        ("curvature nan", _spec(segments=[[200.0, float("nan")]]), ("curvature",), (*NUMBER_WORDS, "nan")),
        (
            "curvature 1e9 (radius below half the width)",
            _spec(segments=[[200.0, 1e9]]),
            ("curvature", "radius"),
            (*NUMBER_WORDS, "width"),
        ),
        ("width_m=0", _spec(width_m=0.0), ("width",), NUMBER_WORDS),
        ("width_m=nan", _spec(width_m=float("nan")), ("width",), NUMBER_WORDS),
        (
            "start_pose [nan, 0, 0]",
            _spec(start_pose=[float("nan"), 0.0, 0.0]),
            ("start_pose", "pose"),
            NUMBER_WORDS,
        ),
        (
            "start_pose of 2 values",
            _spec(start_pose=[0.0, 0.0]),
            ("start_pose", "pose"),
            (*NUMBER_WORDS, "shape", "3"),
        ),
        ("segments []", _spec(segments=[]), ("segment",), (*NUMBER_WORDS, "empty", "at least", "shape")),
        ("segments 'abc'", _spec(segments="abc"), ("segment",), (*NUMBER_WORDS, "shape")),
        ("segments [[1]]", _spec(segments=[[1.0]]), ("segment",), (*NUMBER_WORDS, "shape")),
        ("format_version 99", _spec(format_version=99), ("format_version",), NUMBER_WORDS),
        ("spec is a list", [1, 2], ("spec", "road"), ("mapping", "must", "list")),
    ]
    cases = []
    for text, spec, names, problems in bad:
        cases.append(
            Case(
                "roads",
                "Road.from_spec",
                text,
                names=names,
                problems=problems,
                call=lambda s=spec: Road.from_spec(s),
            )
        )
    cases.append(
        Case(
            "roads",
            "Road.from_spec",
            "30 m in all (shorter than the preview horizon: a valid Road, the env refuses it)",
            ACCEPT,
            call=lambda: Road.from_spec(_spec(segments=[[30.0, 0.0]])),
            accept_check=lambda road: None if road.length_m == 30.0 else f"length {road.length_m}",
        )
    )
    cases.append(
        Case(
            "roads",
            "gym.make HCSDriving-v0 road=",
            "30 m in all (shorter than the 100 m preview horizon)",
            names=("road", "length"),
            problems=(*NUMBER_WORDS, "short", "horizon", "at least"),
            call=lambda: _env_with_road(_spec(segments=[[30.0, 0.0]])),
        )
    )
    for text, spec, names, problems in bad[:2]:
        cases.append(
            Case(
                "roads",
                "gym.make HCSDriving-v0 road=",
                text,
                names=names,
                problems=problems,
                call=lambda s=spec: _env_with_road(s),
            )
        )
        cases.append(
            Case(
                "roads",
                "HCSDriving-v0 reset options road",
                text,
                names=names,
                problems=problems,
                call=_reset(options={"road": spec}),
            )
        )
    return cases


def _env_with_road(spec: Any) -> Any:
    import gymnasium as gym

    import hcs_gym

    return gym.make(hcs_gym.ENV_ID, road=spec).reset(seed=0)


def policy_input_cases(fx: Fixtures) -> list[Case]:
    """Bad observations given to a loaded model's ``predict``."""
    from agents.imitation.hcs import HCSAgent

    def predict(obs: Any) -> Callable[[], Any]:
        return lambda: HCSAgent.load(fx.hcs).predict(obs, deterministic=True)

    bad = [
        (
            "observation of shape (34,)",
            np.zeros(34, dtype=np.float32),
            ("observation", "shape"),
            ("shape", "expected", "35"),
        ),
        ("observation with NaN", np.full(35, np.nan, dtype=np.float32), ("observation",), ("nan", "finite")),
        ("observation 'abc'", "abc", ("observation",), ("shape", "number", "float", "str")),
    ]
    return [
        Case("policy inputs", "HCSAgent.predict", t, names=n, problems=p, call=predict(o))
        for t, o, n, p in bad
    ]
