"""Damaged model files for ``robustness.py``: every saved format, every damage.

:func:`damaged_models` makes each damaged copy once: the damages every :mod:`hcs_gym.files` format
gets (truncated, random bytes, a JSON list for a header, a pickle array...), each format's own
(a huge delay or layer size in the header, a mean of the wrong shape, a NaN weight), and an RL
policy directory's (a pickle payload in SB3's zip, a broken policy.json or normalisation).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import robustness_fixtures as fx_
from robustness_cases import FILE_WORDS, NUMBER_WORDS, Case
from robustness_fixtures import Fixtures

_MODEL_DAMAGES: tuple[tuple[str, Callable[[Path], Any], tuple[str, ...]], ...] = (
    ("truncated", lambda p: fx_.truncate(p), FILE_WORDS),
    ("random bytes", lambda p: fx_.garbage(p), FILE_WORDS),
    ("empty file", lambda p: p.write_bytes(b""), FILE_WORDS),
    ("header is a JSON list", lambda p: fx_.rewrite_model(p, header=lambda h: [1, 2]), ("list", "object")),
    ("no header entry", lambda p: fx_.rewrite_model(p, drop_header=True), ("header",)),
    (
        "format_version 99",
        lambda p: fx_.rewrite_model(p, header=fx_.header_path("format_version", value=99)),
        ("version",),
    ),
    (
        "an object (pickle) array",
        lambda p: fx_.rewrite_model(p, arrays=lambda a: {**a, "extra": np.array([object()], dtype=object)}),
        (*FILE_WORDS, "pickle", "object"),
    ),
)
"""Damages every saved model format gets: (name, edit of a copy, problem words)."""
_SPECIFIC: dict[str, tuple[tuple[str, Callable[[Path], Any], tuple[str, ...], tuple[str, ...]], ...]] = {
    "hcs": (
        (
            "header delay=10**9",
            lambda p: fx_.rewrite_model(p, header=fx_.header_path("representation", "delay", value=10**9)),
            ("delay",),
            NUMBER_WORDS,
        ),
        (
            "header n_r=10**9",
            lambda p: fx_.rewrite_model(p, header=fx_.header_path("representation", "n_r", value=10**9)),
            ("n_r",),
            NUMBER_WORDS,
        ),
        (
            "header n_s=-1",
            lambda p: fx_.rewrite_model(p, header=fx_.header_path("representation", "n_s", value=-1)),
            ("n_s",),
            NUMBER_WORDS,
        ),
        (
            "input mean of the wrong shape",
            lambda p: fx_.rewrite_model(
                p, arrays=fx_.array_edit("cascade/input_mean", lambda a: np.zeros(len(a) + 3))
            ),
            ("input_mean", "mean"),
            ("shape",),
        ),
        (
            "NaN weight",
            lambda p: fx_.rewrite_model(p, arrays=fx_.array_edit("cascade/output_weights", fx_.with_nan)),
            ("weight",),
            ("nan", "finite"),
        ),
    ),
    "bc": (
        (
            "header hidden_layers=[10**9]",
            lambda p: fx_.rewrite_model(p, header=fx_.header_path("hidden_layers", value=[10**9])),
            ("hidden_layers", "hidden"),
            (*NUMBER_WORDS, "large", "fit"),
        ),
        (
            "header delay=10**9",
            lambda p: fx_.rewrite_model(p, header=fx_.header_path("representation", "delay", value=10**9)),
            ("delay",),
            NUMBER_WORDS,
        ),
        (
            "input mean of the wrong shape",
            lambda p: fx_.rewrite_model(
                p, arrays=fx_.array_edit("input_mean", lambda a: np.zeros(len(a) + 3))
            ),
            ("input_mean", "scaler", "mean"),
            ("shape", "fit"),
        ),
        (
            "NaN weight",
            lambda p: fx_.rewrite_model(p, arrays=fx_.array_edit("network.0.weight", fx_.with_nan)),
            ("weight", "network"),
            ("nan", "finite"),
        ),
    ),
    "cascade": (
        (
            "header n_features_in=10**9",
            lambda p: fx_.rewrite_model(p, header=fx_.header_path("n_features_in", value=10**9)),
            ("n_features_in", "inputs"),
            (*NUMBER_WORDS, "shape"),
        ),
        (
            "input mean of the wrong shape",
            lambda p: fx_.rewrite_model(
                p, arrays=fx_.array_edit("input_mean", lambda a: np.zeros(len(a) + 3))
            ),
            ("input_mean", "mean"),
            ("shape",),
        ),
        (
            "NaN weight",
            lambda p: fx_.rewrite_model(p, arrays=fx_.array_edit("hidden_weights", fx_.with_nan)),
            ("weight",),
            ("nan", "finite"),
        ),
    ),
    "measure": (
        (
            "header codebook_size=10**9",
            lambda p: fx_.rewrite_model(p, header=fx_.header_path("codebook_size", value=10**9)),
            ("codebook",),
            (*NUMBER_WORDS, "shape"),
        ),
        (
            "NaN in the codebook",
            lambda p: fx_.rewrite_model(p, arrays=fx_.array_edit("codewords", fx_.with_nan)),
            ("codewords", "codebook"),
            ("nan", "finite"),
        ),
        (
            "scale of the wrong shape",
            lambda p: fx_.rewrite_model(p, arrays=fx_.array_edit("scale", lambda a: np.ones(len(a) + 3))),
            ("scale",),
            ("shape",),
        ),
    ),
}
"""Damages of one format's own fields: (name, edit of a copy, names, problem words)."""
_RL_DAMAGES: tuple[tuple[str, Callable[[Path, Path], Any], tuple[str, ...], tuple[str, ...]], ...] = (
    (
        "SB3-zip directory with a pickle payload in model.zip data",
        lambda p, m: fx_.sb3_data_payload(fx_.sb3_zip_directory(p), m),
        ("model.zip", "pickle", "ppo"),
        (*FILE_WORDS, "pickle", "refus"),
    ),
    (
        "SB3-zip directory with a pickle payload in model.zip policy.pth",
        lambda p, m: fx_.sb3_weights_payload(fx_.sb3_zip_directory(p), m),
        ("model.zip", "policy.pth", "pickle", "ppo"),
        (*FILE_WORDS, "pickle", "refus"),
    ),
    (
        "policy.npz header is a JSON list",
        lambda p, m: fx_.rewrite_model(p / "policy.npz", header=lambda _: [1, 2]),
        ("policy.npz",),
        ("list", "not an", "object"),
    ),
    ("policy.npz truncated", lambda p, m: fx_.truncate(p / "policy.npz"), ("policy.npz",), FILE_WORDS),
    ("policy.npz random bytes", lambda p, m: fx_.garbage(p / "policy.npz"), ("policy.npz",), FILE_WORDS),
    ("policy.npz missing", lambda p, m: (p / "policy.npz").unlink(), ("policy.npz", "ppo"), FILE_WORDS),
    (
        "policy.npz action_repeat=10**9",
        lambda p, m: fx_.rewrite_model(p / "policy.npz", header=fx_.set_key("action_repeat", 10**9)),
        ("action_repeat",),
        NUMBER_WORDS,
    ),
    (
        "policy.npz action_repeat='x'",
        lambda p, m: fx_.rewrite_model(p / "policy.npz", header=fx_.set_key("action_repeat", "x")),
        ("action_repeat",),
        NUMBER_WORDS,
    ),
    (
        "policy.npz algo 'bogus'",
        lambda p, m: fx_.rewrite_model(p / "policy.npz", header=fx_.set_key("algo", "bogus")),
        ("bogus", "algo"),
        ("unknown", "not", "must", "of"),
    ),
    (
        "policy.npz NaN weight",
        lambda p, m: fx_.rewrite_model(p / "policy.npz", arrays=fx_.first_weight_edit(fx_.with_nan)),
        ("policy.npz",),
        ("nan", "finite"),
    ),
    (
        "policy.npz weight of the wrong shape",
        lambda p, m: fx_.rewrite_model(
            p / "policy.npz", arrays=fx_.first_weight_edit(lambda a: np.zeros((a.shape[0] + 3, *a.shape[1:])))
        ),
        ("policy.npz",),
        ("shape",),
    ),
)
"""Damages of an RL policy directory: (name, edit of a copy given the payload marker, names, words)."""


@dataclass(frozen=True)
class DamagedModel:
    """A damaged copy of a fixture model: its kind ("hcs", "bc", "cascade", "measure", "ppo")."""

    kind: str
    damage: str
    path: Path
    names: tuple[str, ...]
    problems: tuple[str, ...]
    marker: Path | None = None


def damaged_models(fx: Fixtures) -> list[DamagedModel]:
    """Every damage of every saved model format, each on its own copy (made now)."""
    models = []
    sources = {"hcs": fx.hcs, "bc": fx.bc, "cascade": fx.cascade, "measure": fx.measure}
    root = fx.root / "damaged-models"
    for kind, source in sources.items():
        damages = [(n, make, (), words) for n, make, words in _MODEL_DAMAGES] + list(_SPECIFIC[kind])
        for k, (name, make, names, problems) in enumerate(damages):
            path = fx_.copied(source, root / f"{kind}-{k:02d}.npz")
            make(path)
            models.append(DamagedModel(kind, name, path, (path.name, *names), problems))
    for k, (name, make, names, problems) in enumerate(_RL_DAMAGES):
        path = fx_.copied(fx.ppo, root / f"ppo-{k:02d}")
        marker = root / f"ppo-{k:02d}.payload-ran"
        make(path, marker)
        models.append(DamagedModel("ppo", name, path, (path.name, *names), problems, marker))
    return models


def _loader(kind: str) -> Callable[[Path], Any]:
    from agents.cascade import CascadeRegressor
    from agents.imitation.bc import BCAgent
    from agents.imitation.hcs import HCSAgent
    from agents.rl import load_rl_policy
    from hcs_gym.similarity import StochasticSimilarity

    loaders = {
        "hcs": HCSAgent.load,
        "bc": BCAgent.load,
        "cascade": CascadeRegressor.load,
        "measure": StochasticSimilarity.load,
        "ppo": load_rl_policy,
    }
    return loaders[kind]


LOADER_NAMES = {
    "hcs": "HCSAgent.load",
    "bc": "BCAgent.load",
    "cascade": "CascadeRegressor.load",
    "measure": "StochasticSimilarity.load",
    "ppo": "load_rl_policy",
}


def model_file_cases(fx: Fixtures, models: list[DamagedModel]) -> list[Case]:
    """Every damaged model given to its loader; a missing file and a directory to each loader."""
    cases = [
        Case(
            "model files",
            LOADER_NAMES[m.kind],
            m.damage,
            names=m.names,
            problems=m.problems,
            call=lambda m=m: _loader(m.kind)(m.path),
            marker=m.marker,
        )
        for m in models
    ]
    for kind, name in LOADER_NAMES.items():
        missing = fx.root / f"no-such-{kind}.npz"
        cases.append(
            Case(
                "model files",
                name,
                "a missing file",
                names=(missing.name,),
                problems=FILE_WORDS,
                call=lambda k=kind, p=missing: _loader(k)(p),
            )
        )
        if kind != "ppo":
            cases.append(
                Case(
                    "model files",
                    name,
                    "a directory",
                    names=(fx.root.name,),
                    problems=FILE_WORDS,
                    call=lambda k=kind: _loader(k)(fx.root),
                )
            )
    cases.append(
        Case(
            "model files",
            "HCSAgent.load",
            "a BC model file (another format)",
            names=(fx.bc.name,),
            problems=("format", "not a"),
            call=lambda: _loader("hcs")(fx.bc),
        )
    )
    return cases
