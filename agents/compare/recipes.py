"""How a scripted preset's imitation models are made: its demonstrations and its input representation.

These are the documented settings (docs, "The HCS agent and evaluation": "Closed-loop drift and the
remedy" and "Representation per driver"; ``experiments/hcs_agent.py``),
used for the HCS model and, unchanged, for the BC model of the same driver:

* demonstrations: the preset (motor-noise seed 1, as the shipped training sets) recorded on the
  random roads 100, 101, ... with held command pulses injected (DART; 0.01 rad / 800 N, held 1 s,
  on half the windows), the driver's intended command stored as the training target;
* representation: theta = n_s, n_c, tau, delay and the pedal output chosen for the preset by the
  input selection (``experiments/input_selection.py --write-recipe``, :mod:`agents.selection`), read
  from the committed data file :data:`SELECTED_FILE` (with the hand theta it replaced, the search's
  values, the final figures and how it was made) where it is ``adopted`` - measured no worse than the
  hand recipe on the worst training seed's sigma / ceiling and completion; a preset missing from it
  or whose theta was not adopted gets the hand recipe
  (:func:`hand_representation`): n_s = n_c = 2, all 15 road points, tau = 1 (a decision every step),
  delay = the control delay :func:`agents.imitation.estimation.estimate_delay` reads off the
  preset's shipped demonstrations (:func:`preset_delay`; the same estimator a person's recordings
  get - it finds each preset's known ``delay_steps``), the continuous pedal;
* the HCS model (:func:`preset_agent`): at most :data:`HIDDEN_UNITS` hidden units, and the
  steering deadband read off its demonstrations (``steer_deadband_rad="auto"``,
  :func:`agents.imitation.demonstrations.steer_deadband`: 0 for the smooth presets, ~0.012 rad for
  oliver, ~0.006 for tim) - it brings the abrupt drivers' models much closer to them in sigma
  (oliver 0.37 -> 0.55, tim 0.59 -> 0.83 of the ceiling), free for tim, at some cost in oliver's
  completion over training seeds (README, "Fidelity benchmark").

:func:`shipped_demonstrations` names the shipped datasets the same models train on without recording
anything (``hcs-gym demo``, ``experiments/hcs_fidelity.py``): the preset's clean training runs (roads
100-102) and its perturbed run from rest (road 103, the same pulses) - ``recordings/make_recordings.py``.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path
from typing import Any

from agents.imitation.estimation import DelayEstimate, estimate_delay
from agents.imitation.hcs import HCSAgent
from agents.scripted import PRESETS, preset
from hcs_gym.recording import DriverInfo, record_unless_complete
from hcs_gym.recording.perturbation import DEMONSTRATION_PERTURBATION
from hcs_gym.recording.shipped import shipped_dataset
from hcs_gym.representation import InputRepresentation

DEMONSTRATION_ROAD_SEED = 100
"""First random road of the demonstrations (the shipped training sets' roads)."""
DEMONSTRATION_NOISE_SEED = 1
"""Motor-noise seed of the preset that records them."""
HIDDEN_UNITS = 10
"""Hidden units of a preset's HCS model (at most; README, "Representation per driver")."""
SELECTED_FILE = Path(__file__).with_name("selected_representations.json")
"""The presets' theta selected by ``experiments/input_selection.py`` (module docstring)."""
HAND_PEDAL = "continuous"


def check_preset(name: str) -> str:
    """``name`` if it is a scripted preset, else ValueError listing them."""
    if name not in PRESETS:
        raise ValueError(f"unknown scripted driver {name!r}; presets: {list(PRESETS)}")
    return name


@lru_cache(maxsize=32)
def _delay_of(datasets: tuple[Path, ...]) -> DelayEstimate:
    return estimate_delay(datasets)


def preset_delay(name: str) -> DelayEstimate:
    """The control delay read off preset ``name``'s shipped demonstrations
    (:func:`agents.imitation.estimation.estimate_delay`), computed once per set of datasets."""
    return _delay_of(tuple(path.resolve() for path in shipped_demonstrations(name)))


def hand_representation(name: str) -> InputRepresentation:
    """The hand recipe's input representation of preset ``name`` (module docstring)."""
    return InputRepresentation(n_s=2, n_c=2, n_r=15, tau=1, delay=preset_delay(check_preset(name)).steps)


@lru_cache(maxsize=1)
def _selected() -> dict[str, Any]:
    if not SELECTED_FILE.is_file():
        return {}
    try:
        presets = json.loads(SELECTED_FILE.read_text(encoding="utf-8"))["presets"]
    except (ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{SELECTED_FILE}: damaged selected representations ({error!r})") from error
    return dict(presets)


def selected_theta(name: str) -> dict[str, Any] | None:
    """The theta the input selection chose for preset ``name`` where it was adopted
    (:data:`SELECTED_FILE`), else None."""
    entry = _selected().get(check_preset(name))
    return dict(entry["theta"]) if entry is not None and entry.get("adopted") is True else None


def preset_representation(name: str) -> InputRepresentation:
    """The input representation of ``name``'s models: the selected theta, else the hand recipe's
    (module docstring)."""
    theta = selected_theta(name)
    if theta is None:
        return hand_representation(name)
    values = {key: int(theta[key]) for key in ("n_s", "n_c", "tau", "delay")}
    return InputRepresentation(n_r=15, **values)


def preset_pedal_output(name: str) -> str:
    """The pedal output model of ``name``'s models: the selected one, else the continuous pedal."""
    theta = selected_theta(name)
    return HAND_PEDAL if theta is None else str(theta["pedal_output"])


def preset_agent(
    name: str, random_state: int = 0, representation: InputRepresentation | None = None, **overrides: Any
) -> HCSAgent:
    """An unfitted HCS model of preset ``name`` (module docstring): its representation (or
    ``representation``) and pedal output,
    :data:`HIDDEN_UNITS` hidden units at most, the steering deadband read off its training data;
    ``overrides`` are further :class:`~agents.imitation.hcs.HCSAgent` keyword arguments."""
    representation = preset_representation(name) if representation is None else representation
    settings: dict[str, Any] = {
        "max_hidden_units": HIDDEN_UNITS,
        "steer_deadband_rad": "auto",
        "pedal_output": preset_pedal_output(name),
        **overrides,
    }
    return HCSAgent(representation, random_state=random_state, **settings)


def shipped_demonstrations(name: str) -> list[Path]:
    """The shipped datasets preset ``name``'s models train on (module docstring)."""
    return [shipped_dataset(check_preset(name), split) for split in ("train", "perturbed")]


def demonstrations(
    name: str, out: str | Path, n_episodes: int, road_length_m: float, progress: bool = True
) -> Path:
    """The perturbed demonstrations of preset ``name`` in the dataset ``out``: reused when ``out``
    already holds ``n_episodes`` readable episodes, else (re)recorded."""
    driver = preset(check_preset(name), seed=DEMONSTRATION_NOISE_SEED)
    return record_unless_complete(
        driver,
        DriverInfo.of(driver, name, "scripted"),
        out,
        n_episodes=n_episodes,
        road_seed=DEMONSTRATION_ROAD_SEED,
        road_length_m=road_length_m,
        perturbation=DEMONSTRATION_PERTURBATION,
        progress=progress,
    )
