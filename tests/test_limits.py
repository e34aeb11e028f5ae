"""Sizes from files, options and arguments are bounded before anything is allocated (hcs_gym.limits)."""

from __future__ import annotations

import io
import json
import tracemalloc
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from agents.cascade import CascadeRegressor
from agents.cascade.scaling import Standardizer
from agents.imitation.bc import BCAgent, BCModelFileError, build_network
from agents.imitation.hcs import HCSAgent, HCSModelFileError
from hcs_gym import limits
from hcs_gym.files import ModelFileError, read_model_file
from hcs_gym.layout import OBS_SIZE
from hcs_gym.representation import InputRepresentation
from hcs_gym.road import RandomRoadConfig, Road, random_road, s_curve
from hcs_gym.similarity.measure import StochasticSimilarity
from hcs_gym.vector_env import HCSDrivingVectorEnv

REPRESENTATION = InputRepresentation(1, 1, n_r=1)  # 3 + 2 + 2 = 7 inputs


@pytest.fixture(scope="module")
def hcs_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small saved HCS model (a linear cascade on random data)."""
    rng = np.random.default_rng(0)
    X = rng.normal(size=(64, REPRESENTATION.n_inputs))
    regressor = CascadeRegressor(max_hidden_units=0, random_state=0).fit(
        X, X[:, :2] @ [[1.0, 0.0], [0.0, 2.0]]
    )
    agent = HCSAgent(REPRESENTATION)
    agent.regressor_ = regressor
    return agent.save(tmp_path_factory.mktemp("hcs") / "model.npz")


def edited(path: Path, target: Path, header: dict | None = None, **arrays: np.ndarray) -> Path:
    """A copy of a model file with header fields and arrays replaced."""
    data = dict(np.load(path, allow_pickle=False))
    if header is not None:
        data["header"] = np.array(json.dumps({**json.loads(str(data["header"])), **header}))
    np.savez(target, **{**data, **{name.replace("__", "/"): value for name, value in arrays.items()}})
    return target


# -- eq. (11) representation: histories, tau and delay <= one episode ---------------------------------
def test_representation_bounds_hold_at_the_limit_and_refuse_beyond() -> None:
    assert limits.EPISODE_STEPS == 15_000
    at_limit = InputRepresentation(1, 1, delay=15_000)
    assert at_limit.target_offset == 15_000
    assert at_limit.new_buffer(1).rows.shape == (1, 1, 5)
    assert InputRepresentation(2, 2, tau=15_000).history_steps == 15_000
    with pytest.raises(ValueError, match=r"delay must be at most 15000 steps .*300 s episode.* got 15001"):
        InputRepresentation(1, 1, delay=15_001)
    with pytest.raises(ValueError, match=r"history span .* at most 15000 steps"):
        InputRepresentation(3, 1, tau=7_501)
    with pytest.raises(ValueError, match="n_s must be at most 15000"):
        InputRepresentation(10**9, 1)


def test_huge_delay_in_a_model_header_is_refused_on_load_before_allocating(
    hcs_file: Path, tmp_path: Path
) -> None:
    rep = {**REPRESENTATION.to_dict(), "delay": 10**9}
    bad = edited(hcs_file, tmp_path / "delay.npz", header={"representation": rep})
    tracemalloc.start()
    try:
        with pytest.raises(HCSModelFileError, match=r"delay\.npz: .*delay must be at most 15000 steps"):
            HCSAgent.load(bad)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20 * 2**20


def test_history_buffers_for_a_batch_are_refused_with_their_estimate(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match=r"n_cars=1000000000 needs about [\d.,]+ GiB for the history of"):
        REPRESENTATION.new_buffer(10**9)
    monkeypatch.setattr(limits, "physical_memory_bytes", lambda: 2**20)  # a 1 MiB machine
    with pytest.raises(ValueError, match=r"4000 samples of .* needs about"):
        REPRESENTATION.features(np.zeros((4000, OBS_SIZE), np.float32))
    assert REPRESENTATION.features(np.zeros((10, OBS_SIZE), np.float32)).shape == (10, 7)


# -- memory: at most half the machine ------------------------------------------------------------------
def test_memory_check_allows_half_the_machine_and_skips_when_unknown(monkeypatch: pytest.MonkeyPatch) -> None:
    assert limits.physical_memory_bytes() is None or limits.physical_memory_bytes() > 0
    monkeypatch.setattr(limits, "physical_memory_bytes", lambda: 100 * 2**30)
    limits.check_memory(50 * 2**30, "x", "y")
    with pytest.raises(
        ValueError, match=r"^x needs about 50 GiB for y; this machine has 100 GiB; at most half"
    ):
        limits.check_memory(50 * 2**30 + 1, "x", "y")
    monkeypatch.setattr(limits, "physical_memory_bytes", lambda: None)
    limits.check_memory(10**30, "x", "y")


@pytest.mark.parametrize(
    "make",
    [
        lambda: HCSDrivingVectorEnv(num_envs=10**9),
        lambda: gym.make_vec("HCSDriving-v0", num_envs=10**9, vectorization_mode="vector_entry_point"),
    ],
)
def test_vector_env_of_too_many_cars_is_refused_with_the_estimate(make) -> None:
    message = r"num_envs=1000000000 needs about [\d,]+ GiB for the simulation's arrays; this machine has "
    with pytest.raises(ValueError, match=message + r"[\d.,]+ GiB; at most half of it may be used"):
        make()


def test_vector_env_estimate_counts_the_random_road_tables(monkeypatch: pytest.MonkeyPatch) -> None:
    HCSDrivingVectorEnv(num_envs=2).close()
    monkeypatch.setattr(limits, "physical_memory_bytes", lambda: 2**20)
    with pytest.raises(ValueError, match="num_envs=100 needs about"):
        HCSDrivingVectorEnv(num_envs=100, random_road={"length_m": 100_000.0})


# -- roads: <= 100 km, segment and table rows bounded ----------------------------------------------------
def test_a_1e12_m_arc_in_a_road_spec_is_refused() -> None:
    spec = {"format_version": 1, "width_m": 8.0, "start_pose": [0, 0, 0], "segments": [[1e12, 0.01]]}
    with pytest.raises(ValueError, match=r"road length .* at most 100000 m \(100 km\), got 1000000000000"):
        Road.from_spec(spec)
    with pytest.raises(ValueError, match=r"segment-table rows .* at most 200002"):
        Road([100_000.0], [1000.0], 1e-3)  # a 1 mm arc wound 16 million times
    with pytest.raises(ValueError, match="number of segments must be at most 100000"):
        Road(np.ones(100_001), np.zeros(100_001), 8.0)
    assert Road(np.ones(100_000), np.zeros(100_000), 8.0).length_m == pytest.approx(100_000.0)


def test_random_roads_and_s_curves_are_bounded() -> None:
    with pytest.raises(ValueError, match=r"random road length_m must be finite and at most 100000 m"):
        random_road(0, length_m=1e12)
    with pytest.raises(ValueError, match="straight_range_m"):
        random_road(0, straight_range_m=(20.0, 1e12))
    with pytest.raises(ValueError, match="s_curve radius_m must be finite and at most 100000 m"):
        s_curve(1e12)
    with pytest.raises(ValueError, match="s_curve arc length"):
        s_curve(100.0, turn_angle_rad=1e10)
    assert random_road(0, length_m=100_000.0).length_m == pytest.approx(100_000.0)
    densest = RandomRoadConfig(
        length_m=100_000.0,
        radius_range_m=(5.0, 5.0),
        turn_angle_range_rad=(1e-6, 1e-6),
        straight_range_m=(5.0, 5.0),
    )
    assert densest.max_table_rows <= limits.MAX_TABLE_ROWS
    with pytest.raises(ValueError, match="median_xy spacing_m=1e-09 needs about"):
        random_road(0).median_xy(1e-9)


# -- model files: declared sizes, shapes against the header, finite values -----------------------------------
def test_an_npz_entry_declaring_a_huge_array_is_refused_before_it_is_read(
    hcs_file: Path, tmp_path: Path
) -> None:
    bad = tmp_path / "bomb.npz"
    with zipfile.ZipFile(hcs_file) as source, zipfile.ZipFile(bad, "w") as target:
        for name in source.namelist():
            target.writestr(name, source.read(name))
        header = {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}
        buffer = io.BytesIO()
        np.lib.format.write_array_header_1_0(buffer, header)  # the magic and a header, no data
        target.writestr("huge.npy", buffer.getvalue())
    with pytest.raises(
        HCSModelFileError, match=r"bomb\.npz: loading this HCS model file needs about [\d,]+ GiB"
    ):
        HCSAgent.load(bad)
    with pytest.raises(ModelFileError, match="needs about"):
        read_model_file(bad, "hcs-gym/hcs-agent", 2)


def test_hcs_model_arrays_are_checked_against_the_header(hcs_file: Path, tmp_path: Path) -> None:
    HCSAgent.load(hcs_file)
    short_mean = edited(hcs_file, tmp_path / "mean.npz", cascade__input_mean=np.zeros(3))
    with pytest.raises(
        HCSModelFileError, match=r"mean\.npz: .*'input_mean' has shape \(3,\), expected \(7,\)"
    ):
        HCSAgent.load(short_mean)
    weights = np.load(hcs_file)["cascade/output_weights"].copy()
    weights[1, 2] = np.nan
    nan = edited(hcs_file, tmp_path / "nan.npz", cascade__output_weights=weights)
    with pytest.raises(HCSModelFileError, match=r"nan\.npz: .*'output_weights' holds nan at index \(1, 2\)"):
        HCSAgent.load(nan)
    zero_scale = edited(hcs_file, tmp_path / "scale.npz", cascade__output_scale=np.zeros(2))
    with pytest.raises(HCSModelFileError, match=r"'output_scale' holds 0\.0 at index"):
        HCSAgent.load(zero_scale)


def test_bc_model_layers_and_values_are_checked_before_the_network_is_built(tmp_path: Path) -> None:
    agent = BCAgent(REPRESENTATION, hidden_layers=(3,))
    agent.network_ = build_network(REPRESENTATION.n_inputs, (3,), "tanh")
    agent.hidden_layers_, agent.steer_deadband_rad_ = (3,), 0.0
    agent.input_scaler_ = Standardizer(np.zeros(7), np.ones(7))
    agent.output_scaler_ = Standardizer(np.zeros(2), np.ones(2))
    path = agent.save(tmp_path / "bc.npz")
    BCAgent.load(path)
    huge = edited(path, tmp_path / "huge.npz", header={"hidden_layers": [10**9]})
    with pytest.raises(BCModelFileError, match=r"huge\.npz: the stored network .* does not fit its header"):
        BCAgent.load(huge)
    weight = np.load(path)["network.0.weight"].copy()
    weight[0, 0] = np.inf
    with pytest.raises(
        BCModelFileError, match=r"inf\.npz: array 'network\.0\.weight' holds inf at index \(0, 0\)"
    ):
        BCAgent.load(edited(path, tmp_path / "inf.npz", **{"network.0.weight": weight}))
    assert torch.get_default_device().type == "cpu"  # the shape-only build left the default alone


def test_similarity_codebook_and_scale_are_checked_against_the_header(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    reference = np.cumsum(rng.normal(size=(640, 3)), axis=0)
    similarity = StochasticSimilarity(
        codebook_size=4, n_states=2, random_state=0, n_restarts=1, channels=("state",) * 3
    ).fit(reference)
    path = similarity.save(tmp_path / "sim.npz")
    assert StochasticSimilarity.load(path).score(reference) == pytest.approx(1.0)
    codewords = np.load(path)["codewords"]
    wide = np.hstack([codewords, codewords[:, :1]])
    with pytest.raises(ModelFileError, match=r"'codewords' has shape \(4, 28\), expected \(4, 27\)"):
        StochasticSimilarity.load(edited(path, tmp_path / "wide.npz", codewords=wide))
    scale = np.load(path)["scale"].copy()
    scale[1] = np.nan
    with pytest.raises(ModelFileError, match=r"'scale' holds nan at index \(1,\)"):
        StochasticSimilarity.load(edited(path, tmp_path / "scale.npz", scale=scale))


def test_cascade_training_refuses_a_candidate_pool_beyond_memory() -> None:
    X = np.random.default_rng(0).normal(size=(32, 4))
    with pytest.raises(ValueError, match=r"n_candidates=100000000, max_hidden_units=10 needs about"):
        CascadeRegressor(n_candidates=10**8).fit(X, X[:, 0])
