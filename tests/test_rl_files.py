"""RL policy files: pickle-free round trip, SB3 zips refused unless trusted, damaged files refused."""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import zipfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from stable_baselines3 import PPO, SAC, TD3

from agents.cli import main as cli_main
from agents.rl import NormalizationState, RLPolicy, load_rl_policy
from agents.rl.policy_file import POLICY_FILE, POLICY_FORMAT, POLICY_FORMAT_VERSION, SB3_ZIP_FILE
from agents.rl.sb3_zip import SB3_MODEL_FILE, SB3_POLICY_FORMAT, SB3_POLICY_RECORD
from agents.rl.vec_env import HCSVecEnv
from hcs_gym.files import read_model_file, write_model_file

ALGORITHMS = {"ppo": (PPO, {"n_steps": 16, "batch_size": 32}), "sac": (SAC, {"buffer_size": 100})}
ALGORITHMS["td3"] = (TD3, {"buffer_size": 100})


def _untrained(algo: str, net_arch: Any = (16, 8)) -> Any:
    cls, kwargs = ALGORITHMS[algo]
    policy_kwargs = {"net_arch": net_arch if isinstance(net_arch, dict) else list(net_arch)}
    return cls("MlpPolicy", HCSVecEnv(2), device="cpu", seed=0, policy_kwargs=policy_kwargs, **kwargs)


def _running_normalization() -> NormalizationState:
    """Running statistics of no particular run: every entry differs, as after training."""
    rng = np.random.default_rng(5)
    state = NormalizationState.initial("running", 0.1, 0.99)
    return replace(
        state, obs_mean=rng.normal(0.0, 3.0, 35), obs_var=rng.uniform(0.5, 40.0, 35), obs_count=7.0
    )


def _observations(n: int = 64) -> np.ndarray:
    space = HCSVecEnv(1).observation_space
    return np.random.default_rng(1).uniform(space.low / 4, space.high / 4, (n, 35)).astype(np.float32)


@pytest.mark.parametrize(
    ("algo", "net_arch"),
    [("ppo", (16, 8)), ("ppo", {"pi": [8], "vf": [4, 4]}), ("sac", (16, 8)), ("td3", (8,))],
)
def test_a_loaded_policy_acts_bit_identically(tmp_path: Path, algo: str, net_arch: Any) -> None:
    policy = RLPolicy(_untrained(algo, net_arch), _running_normalization(), 3, {"training": {"seed": 0}})
    path = policy.save(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [POLICY_FILE]  # no SB3 zip
    loaded = load_rl_policy(tmp_path)
    obs = _observations()
    expected, state = policy.predict(obs)
    actual, loaded_state = loaded.predict(obs)
    np.testing.assert_array_equal(actual, expected)
    for _ in range(4):  # decisions held and renewed alike
        expected, state = policy.predict(obs[::-1], state)
        actual, loaded_state = loaded.predict(obs[::-1], loaded_state)
        np.testing.assert_array_equal(actual, expected)
    sampled = []
    for each in (policy, loaded):
        each.set_random_seed(3)
        sampled.append(each.predict(obs, deterministic=False)[0])
    np.testing.assert_array_equal(sampled[1], sampled[0])
    assert loaded.algo == algo and loaded.action_repeat == 3 and loaded.metadata["training"] == {"seed": 0}
    assert load_rl_policy(path).metadata["network"]["net_arch"] == json.loads(json.dumps(net_arch))


def _pickle_payload_policy_dir(directory: Path, marker: Path) -> Path:
    """A policy directory of SB3's zip format whose model.zip creates ``marker`` when unpickled."""

    class Payload:
        def __reduce__(self) -> tuple[Any, ...]:
            return open, (str(marker), "w")

    directory.mkdir()
    state = NormalizationState.initial("none", 1.0, 0.99)
    record = {"format": SB3_POLICY_FORMAT, "format_version": 1, "algo": "ppo", "action_repeat": 1}
    record |= {"normalization": state.save(directory), "model_file": SB3_MODEL_FILE}
    (directory / SB3_POLICY_RECORD).write_text(json.dumps(record))
    serialized = base64.b64encode(pickle.dumps(Payload())).decode()
    with zipfile.ZipFile(directory / SB3_MODEL_FILE, "w") as archive:
        archive.writestr("data", json.dumps({"policy_class": {":type:": "x", ":serialized:": serialized}}))
    return directory


def test_an_sb3_zip_with_a_pickle_payload_is_refused_unless_trusted(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    marker = tmp_path / "payload-ran"
    crafted = _pickle_payload_policy_dir(tmp_path / "crafted", marker)
    for given in (crafted, crafted / SB3_MODEL_FILE, crafted / SB3_POLICY_RECORD):
        with pytest.raises(
            ValueError, match=r"crafted: an SB3 zip policy, refused: SB3 loads it with pickle"
        ):
            load_rl_policy(given)
    out = tmp_path / "compare"
    assert (
        cli_main(["compare", "--budget", "tiny", "--out", str(out), "--ppo", str(crafted / SB3_MODEL_FILE)])
        == 2
    )
    error = capsys.readouterr().err
    assert "hcs-gym compare: error:" in error and "can run any code" in error and "--trust-pickle" in error
    assert not marker.exists()
    with pytest.raises(ValueError, match=r"model\.zip: cannot load the PPO model"):
        load_rl_policy(crafted, trust_pickle=True)
    assert marker.exists()  # the payload is real: trusting the file ran it


def _rewritten(path: Path, header: dict | None = None, arrays: dict | None = None, drop: str = "") -> Path:
    """The policy file at ``path`` rewritten with header entries and arrays replaced (``drop`` removed)."""
    old_header, old_arrays = read_model_file(path, POLICY_FORMAT, POLICY_FORMAT_VERSION)
    new_arrays = {k: v for k, v in {**old_arrays, **(arrays or {})}.items() if k != drop}
    new_header = {
        k: v for k, v in {**old_header, **(header or {})}.items() if k not in ("format", "format_version")
    }
    return write_model_file(path, POLICY_FORMAT, POLICY_FORMAT_VERSION, new_header, new_arrays)


@pytest.fixture(scope="module")
def saved_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A saved PPO policy (net_arch (16, 8)), to copy and damage."""
    policy = RLPolicy(_untrained("ppo"), _running_normalization(), 3, {"training": {"seed": 0}})
    return policy.save(tmp_path_factory.mktemp("saved"))


def test_damaged_and_foreign_files_are_refused_naming_them(saved_file: Path, tmp_path: Path) -> None:
    path = saved_file
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(path.read_bytes()[:300])
    with pytest.raises(ValueError, match=r"truncated\.npz: not a readable saved RL policy file"):
        load_rl_policy(truncated)
    foreign = tmp_path / "bc.npz"
    write_model_file(foreign, "hcs-gym/bc-agent", 1, {}, {"w": np.zeros(3)})
    with pytest.raises(ValueError, match=r"bc\.npz: not a saved RL policy file \(format 'hcs-gym/bc-agent'"):
        load_rl_policy(foreign)
    later = tmp_path / "later.npz"
    header, arrays = read_model_file(path, POLICY_FORMAT, POLICY_FORMAT_VERSION)
    write_model_file(later, POLICY_FORMAT, 2, header, arrays)
    with pytest.raises(ValueError, match=r"later\.npz: saved RL policy format version 2"):
        load_rl_policy(later)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"empty[/\\]policy\.npz: no such saved RL policy file"):
        load_rl_policy(tmp_path / "empty")


F32 = np.float32
SMALL_OBS = {"observation_space": {"shape": [3], "dtype": "float32"}}
SMALL_BOUNDS = {"observation_space/low": np.zeros(3, F32), "observation_space/high": np.ones(3, F32)}
NEEDS = "the network its header describes needs"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"arrays": {"network/action_net.weight": np.zeros((2, 7), F32)}},
            rf"action_net\.weight is float32 of shape \(2, 7\), {NEEDS} float32 of shape \(2, 8\)",
        ),
        ({"arrays": {"network/action_net.bias": np.zeros(2)}}, r"action_net\.bias is float64 of shape"),
        (
            {"arrays": {"network/action_net.bias": np.array([0.0, np.nan], F32)}},
            "action_net.bias is not finite",
        ),
        ({"drop": "network/value_net.bias"}, r"missing \['value_net\.bias'\]"),
        ({"arrays": {"network/extra": np.zeros(1, F32)}}, r"unexpected \['extra'\]"),
        (
            {"network": {"net_arch": [10**9, 10**9]}},
            r"net_arch \[1000000000, 1000000000\] needs at least \d+ weights, the file holds \d+",
        ),
        (
            {"network": {"net_arch": [16, 7]}},
            rf"policy_net\.2\.weight is float32 of shape \(8, 16\), {NEEDS} float32 of shape \(7, 16\)",
        ),
        ({"network": {"activation": "os.system"}}, "unknown activation 'os.system'"),
        ({"network": {"class": "builtins.eval"}}, "network class 'builtins.eval'"),
        ({"network": {"settings": {"optimizer_class": "x"}}}, "network settings must be some of"),
        ({"network": {"settings": {"use_sde": 1}}}, "network setting use_sde must be a flag"),
        ({"header": {"algo": "dqn"}}, "unknown RL algorithm 'dqn'"),
        ({"header": {"action_repeat": 0}}, "action_repeat must be an integer >= 1"),
        ({"header": SMALL_OBS}, r"observation_space bounds are not floats of shape \(3,\)"),
        ({"header": SMALL_OBS, "arrays": SMALL_BOUNDS}, "observation space .* does not match HCSDriving-v0"),
        ({"arrays": {"action_space/high": np.full(2, 2.0, F32)}}, "action space .* does not match"),
        ({"arrays": {"action_rescaling/high": np.array([0.3, 4000.0], F32)}}, "actions were rescaled to"),
        ({"arrays": {"normalization/obs_var": np.full(35, np.inf)}}, "obs_var must be 35 finite values"),
        ({"drop": "normalization/obs_mean"}, r"damaged normalisation, missing \['obs_mean'\]"),
    ],
)
def test_a_file_whose_parts_do_not_fit_is_refused(
    saved_file: Path, tmp_path: Path, change: dict, message: str
) -> None:
    path = tmp_path / POLICY_FILE
    shutil.copyfile(saved_file, path)
    change = dict(change)
    if "network" in change:
        header, _ = read_model_file(path, POLICY_FORMAT, POLICY_FORMAT_VERSION)
        change["header"] = {"network": {**header["network"], **change.pop("network")}}
    _rewritten(path, **change)
    with pytest.raises(ValueError, match=message) as refusal:
        load_rl_policy(path)
    assert str(path) in str(refusal.value)


def test_train_rl_writes_sb3_zip_only_when_asked(tmp_path: Path) -> None:
    base = ["train-rl", "--algo", "sac", "--timesteps", "64", "--n-envs", "2", "--eval-roads", "0", "--quiet"]
    assert cli_main([*base, "--out", str(tmp_path / "plain")]) == 0
    assert sorted(p.name for p in (tmp_path / "plain").iterdir()) == [POLICY_FILE]
    assert cli_main([*base, "--out", str(tmp_path / "zip"), "--save-sb3-zip"]) == 0
    assert sorted(p.name for p in (tmp_path / "zip").iterdir()) == [POLICY_FILE, SB3_ZIP_FILE]
    obs = _observations(8)
    np.testing.assert_array_equal(
        load_rl_policy(tmp_path / "zip").predict(obs)[0], load_rl_policy(tmp_path / "plain").predict(obs)[0]
    )
    with pytest.raises(ValueError, match="refused: SB3 loads it with pickle"):
        load_rl_policy(tmp_path / "zip" / SB3_ZIP_FILE)
