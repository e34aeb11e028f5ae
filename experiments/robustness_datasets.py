"""Damaged recordings for ``robustness.py``: every damage as data, the API cases over them.

:func:`damaged_datasets` makes each damaged copy of the fixture dataset once; the API cases here and
the command-line cases of ``robustness_cli_files.py`` read them. A :class:`Damage` is a
name, how it is made, the words a clear refusal holds, and whether it breaks the whole dataset or
one episode.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import robustness_fixtures as fx_
from robustness_cases import ACCEPT, FILE_WORDS, NUMBER_WORDS, Case
from robustness_fixtures import Fixtures

EPISODE_FILE = "episode_00000.hdf5"
ENV_WORDS = ("not", "unknown", "accepted", "must", "spec", "generator", "register")


@dataclass(frozen=True)
class Damage:
    """One way to damage a dataset: ``make(copy)`` edits a fresh copy; ``level`` is "dataset" (no
    episode can be listed) or "episode" (episode 0 is damaged, the other intact)."""

    name: str
    make: Callable[[Path], Any]
    names: tuple[str, ...]
    problems: tuple[str, ...]
    level: str = "episode"


def _meta(edit: Callable[[dict[str, Any]], Any]) -> Callable[[Path], Any]:
    return lambda path: fx_.rewrite_episode(path, 0, metadata=edit)


def _env_kwargs(value: dict[str, Any]) -> Callable[[Path], Any]:
    return _meta(fx_.set_key("env_kwargs", value))


def _huge_arc(document: dict[str, Any]) -> dict[str, Any]:
    document["road_spec"] = {**document["road_spec"], "segments": [[1e12, 0.001]]}
    return document


DAMAGES = (
    Damage(
        "metadata.json is a JSON list",
        lambda p: (p / fx_.METADATA).write_text("[1, 2]"),
        ("metadata.json",),
        ("list", "not an object"),
        "dataset",
    ),
    Damage(
        "metadata.json truncated",
        lambda p: fx_.truncate(p / fx_.METADATA),
        ("metadata.json",),
        FILE_WORDS,
        "dataset",
    ),
    Damage(
        "metadata.json empty",
        lambda p: (p / fx_.METADATA).write_text(""),
        ("metadata.json",),
        FILE_WORDS,
        "dataset",
    ),
    Damage(
        "metadata.json random bytes",
        lambda p: fx_.garbage(p / fx_.METADATA),
        ("metadata.json",),
        FILE_WORDS,
        "dataset",
    ),
    Damage(
        "manifest entry ../../etc/hostname",
        lambda p: fx_.edit_manifest_entry(p, 0, file="../../etc/hostname"),
        ("../../etc/hostname",),
        ("inside", "relative", "outside"),
        "dataset",
    ),
    Damage(
        "manifest entry /etc/hostname",
        lambda p: fx_.edit_manifest_entry(p, 0, file="/etc/hostname"),
        ("/etc/hostname",),
        ("inside", "relative", "absolute"),
        "dataset",
    ),
    Damage(
        "manifest total_steps 10**12",
        lambda p: fx_.edit_manifest_entry(p, 0, total_steps=10**12),
        ("total_steps",),
        NUMBER_WORDS,
        "dataset",
    ),
    Damage(
        "manifest without its hcs_gym object",
        lambda p: fx_.edit_json(p / fx_.METADATA, lambda d: {k: v for k, v in d.items() if k != "hcs_gym"}),
        ("hcs_gym", "manifest"),
        ("no ", "missing", "not written"),
        "dataset",
    ),
    Damage(
        "main_data.hdf5 missing",
        lambda p: (p / "data" / "main_data.hdf5").unlink(),
        ("main_data.hdf5",),
        ("missing",),
        "dataset",
    ),
    Damage(
        "episode file truncated",
        lambda p: fx_.truncate(p / fx_.EPISODE_0),
        (EPISODE_FILE,),
        ("damaged", "truncated", "sha"),
    ),
    Damage("episode file missing", lambda p: (p / fx_.EPISODE_0).unlink(), (EPISODE_FILE,), ("missing",)),
    Damage(
        "episode file random bytes (checksum fixed)",
        lambda p: fx_.rewrite_episode(p, 0, raw=np.random.default_rng(1).bytes(4096)),
        (EPISODE_FILE,),
        (*FILE_WORDS, "valid"),
    ),
    Damage(
        "env_id 'this:Foo-v0'",
        _meta(fx_.set_key("env_id", "this:Foo-v0")),
        ("this:Foo-v0", "env_id"),
        ENV_WORDS,
    ),
    Damage("env_kwargs {'bogus': 1}", _env_kwargs({"bogus": 1}), ("bogus",), ENV_WORDS),
    Damage("env_kwargs speed_mps='fast'", _env_kwargs({"speed_mps": "fast"}), ("speed_mps",), ENV_WORDS),
    Damage(
        "env_kwargs action_repeat=1.5", _env_kwargs({"action_repeat": 1.5}), ("action_repeat",), ENV_WORDS
    ),
    Damage(
        "env_kwargs road is a generator call",
        _env_kwargs({"road": {"generator": "s_curve", "radius_m": 60}}),
        ("road",),
        ENV_WORDS,
    ),
    Damage(
        "road_spec with a 1e12 m arc",
        _meta(_huge_arc),
        ("road_spec", "length", "segment"),
        (*NUMBER_WORDS, "long", "large"),
    ),
    Damage("episode metadata is a JSON list", _meta(lambda d: [1, 2]), ("metadata",), ("list", "object")),
    Damage(
        "episode metadata n_steps 'many'", _meta(fx_.set_key("n_steps", "many")), ("n_steps",), NUMBER_WORDS
    ),
    Damage(
        "NaN in observations",
        lambda p: fx_.rewrite_episode(p, 0, arrays=fx_.set_value("observations", 5, np.nan)),
        ("observations",),
        ("nan",),
    ),
    Damage(
        "NaN in actions",
        lambda p: fx_.rewrite_episode(p, 0, arrays=fx_.set_value("actions", 5, np.nan)),
        ("commands", "actions"),
        ("nan",),
    ),
    Damage(
        "NaN in rewards",
        lambda p: fx_.rewrite_episode(p, 0, arrays=fx_.set_value("rewards", 5, np.nan)),
        ("rewards",),
        ("nan",),
    ),
    Damage(
        "observations claiming 10**8 rows",
        lambda p: fx_.rewrite_episode(p, 0, arrays=fx_.claim_rows("observations", 10**8)),
        ("observations",),
        ("shape", "rows"),
    ),
)
"""Every damage of a dataset the cases use."""
CLI_DAMAGES = (
    "metadata.json is a JSON list",
    "manifest entry ../../etc/hostname",
    "episode file truncated",
    "env_id 'this:Foo-v0'",
    "env_kwargs {'bogus': 1}",
    "road_spec with a 1e12 m arc",
    "NaN in observations",
    "observations claiming 10**8 rows",
)
"""The damages also given to the commands that read datasets."""


def damaged_datasets(fx: Fixtures) -> dict[str, Path]:
    """damage name -> a damaged copy of the fixture dataset (made now, read by the cases)."""
    paths = {}
    for k, damage in enumerate(DAMAGES):
        path = fx_.copied(fx.dataset, fx.root / "damaged" / f"d{k:02d}-v0")
        damage.make(path)
        paths[damage.name] = path
    return paths


def recording_cases(fx: Fixtures, damaged: dict[str, Path]) -> list[Case]:
    """Every damage given to ``load``, ``check_dataset`` and (env-making damages) ``replay``; the
    documented ways round a damaged episode; a dataset without episodes; stray files on append."""
    from hcs_gym.recording import check_dataset, load, replay

    cases = []
    for damage in DAMAGES:
        path = damaged[damage.name]
        names, problems = damage.names, damage.problems
        cases.append(
            Case(
                "recordings",
                "recording.load",
                damage.name,
                names=names,
                problems=problems,
                call=lambda p=path: load(p),
            )
        )
        if damage.level == "dataset":
            cases.append(
                Case(
                    "recordings",
                    "check_dataset",
                    damage.name,
                    names=names,
                    problems=problems,
                    call=lambda p=path: check_dataset(p),
                )
            )
        else:
            cases.append(
                Case(
                    "recordings",
                    "check_dataset",
                    damage.name,
                    ACCEPT,
                    call=lambda p=path: check_dataset(p),
                    accept_check=_reports_episode_0(names),
                )
            )
            cases.append(
                Case(
                    "recordings",
                    "recording.load skip_damaged=True",
                    damage.name,
                    ACCEPT,
                    call=lambda p=path: load(p, skip_damaged=True),
                    accept_check=_loaded_rest,
                )
            )
        if damage.name.startswith(("env_", "road_spec")):
            cases.append(
                Case(
                    "recordings",
                    "recording.replay",
                    damage.name,
                    names=names,
                    problems=problems,
                    call=lambda p=path: replay(p),
                )
            )
    for text, episodes in (("episodes=[99]", [99]), ("episodes=[-1]", [-1]), ("episodes=['a']", ["a"])):
        cases.append(
            Case(
                "recordings",
                "recording.load",
                text,
                names=("episode",),
                problems=("range", "out of", "invalid", "integer", "is not one of"),
                call=lambda e=episodes: load(fx.dataset, e),
            )
        )
    cases.append(
        Case(
            "recordings",
            "recording.replay",
            "a dataset with no episodes",
            names=(fx.empty_dataset.name,),
            problems=("no episode", "empty"),
            call=lambda: replay(fx.empty_dataset),
        )
    )
    cases.append(
        Case(
            "recordings",
            "recording.load",
            "a file, not a dataset",
            names=(fx.a_file.name,),
            problems=("not a dataset",),
            call=lambda: load(fx.a_file),
        )
    )
    stray = fx.root / "append-stray-v0"
    cases.append(
        Case(
            "recordings",
            "DatasetWriter append",
            "stray files in data/episodes (an uncommitted episode, a user's file)",
            ACCEPT,
            call=lambda: _append_with_strays(fx, stray),
            accept_check=lambda n: None if n == 3 else f"{n} episodes after the append, expected 3",
            guard=(stray,),
            may_change=("metadata.json", "main_data.hdf5"),
        )
    )
    return cases


def _reports_episode_0(names: tuple[str, ...]) -> Callable[[Any], str | None]:
    def check(statuses: Any) -> str | None:
        damaged = [s for s in statuses if not s.intact]
        if [s.index for s in damaged] != [0]:
            return f"damaged episodes reported: {[s.index for s in damaged]}, expected [0]"
        problem = damaged[0].problem.lower()
        return None if any(n.lower() in problem for n in names) else f"the report does not name {names}"

    return check


def _loaded_rest(episodes: Any) -> str | None:
    return (
        None if [e.index for e in episodes] == [1] else f"loaded {[e.index for e in episodes]}, expected [1]"
    )


def _append_with_strays(fx: Fixtures, path: Path) -> int:
    """Put an uncommitted episode file and a user's file into a dataset copy, then append."""
    import shutil

    from agents.scripted import preset
    from hcs_gym.recording import DriverInfo, record

    fx_.copied(fx.dataset, path)
    episodes = path / "data" / "episodes"
    shutil.copy2(episodes / "episode_00001.hdf5", episodes / "episode_00002.hdf5")
    (episodes / "my-notes.txt").write_text("the user's own file\n")
    driver = preset("stan", seed=0)
    record(
        driver,
        DriverInfo.of(driver, "stan", "scripted"),
        path,
        n_episodes=1,
        road_seed=5,
        road_length_m=fx_.ROAD_LENGTH_M,
        mode="append",
        progress=False,
    )
    from hcs_gym.recording.storage import read_manifest

    return read_manifest(path).n_episodes
