"""Policy directories of SB3's zip format (earlier hcs-gym versions): loaded only when trusted.

Such a directory holds ``model.zip`` (SB3's save: a zip whose entries are unpickled on load, so the
file can run any code it holds), ``normalization.npz`` and ``policy.json`` (format
``hcs-gym-rl-policy``, version 1: algorithm, action repeat, normalisation flags, training record).
:func:`read_sb3_policy_dir` refuses it unless the caller passes ``trust_pickle=True`` - before it
opens any zip - and then loads the SB3 model on the CPU and keeps its acting network, so it can be
saved once in the pickle-free format (``load_rl_policy(OLD, trust_pickle=True).save(NEW)``).
"""

from __future__ import annotations

import json
from pathlib import Path

from agents.rl.network import acting_network, algorithm_class, zero_schedule
from agents.rl.normalization import NormalizationState
from agents.rl.policy_file import PolicyParts, check_spaces
from agents.rl.settings import check_algorithm
from hcs_gym.checks import check_positive_int

SB3_POLICY_RECORD = "policy.json"
SB3_POLICY_FORMAT = "hcs-gym-rl-policy"
SB3_POLICY_FORMAT_VERSION = 1
SB3_MODEL_FILE = "model.zip"
_DROPPED = ("format", "format_version", "model_file", "normalization")


def pickle_refusal(path: Path) -> str:
    """Why an SB3 zip is not loaded, and how to proceed."""
    return (
        f"{path}: an SB3 zip policy, refused: SB3 loads it with pickle, and unpickling a file can run any "
        "code it holds. If you trust where it came from, load it once with trust_pickle=True "
        "(hcs-gym compare --trust-pickle) and save it in hcs-gym's pickle-free format: "
        f"python -c \"from agents.rl import load_rl_policy; load_rl_policy('{path}', "
        "trust_pickle=True).save('NEW_DIR')\""
    )


def read_sb3_policy_dir(directory: Path, trust_pickle: bool) -> PolicyParts:
    """The parts of an SB3-zip policy directory (module docstring); ValueError naming the file when it
    is not trusted, incomplete, damaged or of other spaces (:class:`agents.rl.RLPolicy` checks those)."""
    if not trust_pickle:
        raise ValueError(pickle_refusal(directory))
    record_file = directory / SB3_POLICY_RECORD
    try:
        record = json.loads(record_file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"{record_file}: cannot read an RL policy record ({error})") from error
    if not isinstance(record, dict) or record.get("format") != SB3_POLICY_FORMAT:
        raise ValueError(f"{record_file}: not an {SB3_POLICY_FORMAT} file")
    if record.get("format_version") != SB3_POLICY_FORMAT_VERSION:
        raise ValueError(
            f"{record_file}: format version {record.get('format_version')!r} is not supported "
            f"(this hcs-gym reads version {SB3_POLICY_FORMAT_VERSION})"
        )
    try:
        algo = check_algorithm(record["algo"])
        action_repeat = check_positive_int(record["action_repeat"], "action_repeat")
        normalization = NormalizationState.load(directory, record["normalization"])
        model_file = directory / str(record["model_file"])
    except (KeyError, TypeError) as error:
        raise ValueError(f"{record_file}: incomplete RL policy record ({error!r})") from error
    except ValueError as error:
        raise ValueError(f"{record_file}: {error}") from error
    if not model_file.is_file():
        raise ValueError(f"{model_file}: model file missing")
    try:
        # the schedules are only needed to train on: do not unpickle them
        model = algorithm_class(algo).load(
            model_file,
            device="cpu",
            custom_objects={"learning_rate": 0.0, "lr_schedule": zero_schedule, "clip_range": zero_schedule},
        )
    except Exception as error:  # SB3 raises many kinds for a damaged zip
        raise ValueError(f"{model_file}: cannot load the {algo.upper()} model ({error!r})") from error
    found, network = acting_network(model, str(model_file))
    check_spaces(network.observation_space, network.action_space, str(model_file))
    if found != algo:
        raise ValueError(f"{model_file}: a {found.upper()} model, but {record_file} says {algo.upper()}")
    kept = {k: v for k, v in record.items() if k not in _DROPPED}
    return PolicyParts(algo, network, normalization, action_repeat, {**kept, "algo": algo})
