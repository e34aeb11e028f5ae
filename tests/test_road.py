"""Road geometry (hcs_gym.road): closed forms, preview points, generators, highway-env conversion."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hcs_gym.layout import N_PREVIEW, PREVIEW_SPACING_M
from hcs_gym.road import RandomRoadConfig, Road, from_highway_env, random_road, resolve_road, s_curve


def body_to_world(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack(
        [pose[0] + c * points[:, 0] - s * points[:, 1], pose[1] + s * points[:, 0] + c * points[:, 1]]
    )


@given(
    x0=st.floats(-500, 500), y0=st.floats(-500, 500), psi0=st.floats(-4, 4),
    along=st.floats(0, 250), offset=st.floats(-20, 20), psi=st.floats(-3, 3),
)  # fmt: skip
@settings(max_examples=60, deadline=None)
def test_projection_on_a_straight_matches_the_closed_form(
    x0: float, y0: float, psi0: float, along: float, offset: float, psi: float
) -> None:
    road = Road([250.0], [0.0], 60.0, start_pose=(x0, y0, psi0))
    c, s = math.cos(psi0), math.sin(psi0)
    pose = np.array([x0 + along * c - offset * s, y0 + along * s + offset * c, psi])
    got = road.project(pose)
    assert got.arc_length_m == pytest.approx(along, abs=1e-9)
    assert got.lateral_offset_m == pytest.approx(offset, abs=1e-9)
    assert got.heading_error_rad == pytest.approx(math.remainder(psi - psi0, 2 * math.pi), abs=1e-9)


@given(
    radius=st.floats(20, 500), turn=st.sampled_from([1.0, -1.0]), sweep=st.floats(0.1, 5.0),
    fraction=st.floats(0, 1), offset=st.floats(-9, 9),
)  # fmt: skip
@settings(max_examples=60, deadline=None)
def test_projection_on_an_arc_matches_the_closed_form(
    radius: float, turn: float, sweep: float, fraction: float, offset: float
) -> None:
    """A point at polar angle phi and distance rho from the centre: s = R phi, offset = +-(R - rho)."""
    road = Road([radius * sweep], [turn / radius], 20.0)  # sweeps above pi/2 are cut into pieces
    centre = np.array([0.0, turn * radius])
    phi = fraction * sweep  # angle travelled along the arc
    rho = radius - offset * turn  # + offset = to the left of the direction of travel
    angle = -turn * math.pi / 2 + turn * phi
    point = centre + rho * np.array([math.cos(angle), math.sin(angle)])
    got = road.project(np.array([*point, turn * phi]))
    assert got.arc_length_m == pytest.approx(radius * phi, abs=1e-8)
    assert got.lateral_offset_m == pytest.approx(offset, abs=1e-8)
    assert got.heading_error_rad == pytest.approx(0.0, abs=1e-9)
    assert road.point_at(radius * phi) == pytest.approx(
        centre + radius * np.array([math.cos(angle), math.sin(angle)])
    )


def test_projection_from_a_hint_agrees_with_the_full_search() -> None:
    road = random_road(5)
    rng = np.random.default_rng(0)
    s = rng.uniform(0.0, road.length_m, 300)
    offsets = rng.uniform(-3.5, 3.5, 300)
    heading = road.heading_at(s)
    pts = road.point_at(s) + offsets[:, None] * np.column_stack([-np.sin(heading), np.cos(heading)])
    poses = np.column_stack([pts, heading + rng.uniform(-0.3, 0.3, 300)])
    full = road.project(poses)
    hinted = road.project(poses, arc_length_hint_m=s - rng.uniform(0.0, 2.0, 300))
    for a, b in zip(full, hinted, strict=True):
        assert np.allclose(a, b, atol=1e-9)
    assert np.allclose(full.arc_length_m, s, atol=1e-8)
    assert np.allclose(full.lateral_offset_m, offsets, atol=1e-8)


def test_preview_points_lie_on_the_median_at_the_stated_arc_lengths() -> None:
    road = random_road(2)
    rng = np.random.default_rng(1)
    s = rng.uniform(0.0, road.length_m - 50.0, 200)
    heading = road.heading_at(s)
    offsets = rng.uniform(-3.0, 3.0, 200)
    pts = road.point_at(s) + offsets[:, None] * np.column_stack([-np.sin(heading), np.cos(heading)])
    poses = np.column_stack([pts, heading + rng.uniform(-0.5, 0.5, 200)])
    preview = road.preview_points(poses)
    assert preview.shape == (200, N_PREVIEW, 2)
    ahead = s[:, None] + PREVIEW_SPACING_M * np.arange(1, N_PREVIEW + 1)
    expected = road.point_at(ahead)
    for i in range(200):
        world = body_to_world(preview[i], poses[i])
        assert np.max(np.hypot(*(world - expected[i]).T)) < 1e-8


def test_preview_past_the_end_continues_straight_along_the_final_heading() -> None:
    road = Road([120.0, 30.0], [0.0, 1.0 / 40.0], 8.0)
    end = road.point_at(road.length_m)
    psi_end = road.heading_at(road.length_m)
    pose = np.array([*road.point_at(road.length_m - 20.0), road.heading_at(road.length_m - 20.0)])
    world = body_to_world(road.preview_points(pose)[0], pose)
    beyond = np.arange(1, N_PREVIEW + 1) * PREVIEW_SPACING_M - 20.0
    past = beyond > 0
    straight = end + beyond[past, None] * np.array([math.cos(psi_end), math.sin(psi_end)])
    assert np.allclose(world[past], straight, atol=1e-8)


def test_roads_are_tangent_continuous() -> None:
    road = random_road(9)
    boundaries = np.cumsum(road.segment_lengths_m)[:-1]
    for s in boundaries:
        before, after = s - 1e-7, s + 1e-7
        assert np.allclose(road.point_at(before), road.point_at(after), atol=1e-6)
        assert road.heading_at(before) == pytest.approx(road.heading_at(after), abs=1e-8)


def test_spec_round_trips_through_json_exactly() -> None:
    for road in (
        random_road(3),
        s_curve(35.0),
        Road([50.0, 80.0], [0.01, -0.02], 7.0, start_pose=(3.0, -2.0, 1.0)),
    ):
        copy = Road.from_spec(json.loads(json.dumps(road.spec)))
        assert copy == road
        assert np.array_equal(copy.table, road.table)
        assert resolve_road(road.spec) == road


def test_random_roads_are_reproducible_and_follow_their_parameters() -> None:
    config = RandomRoadConfig()
    a, b, c = random_road(17), random_road(17), random_road(18)
    assert a == b and a != c
    for road in (a, c):
        assert road.length_m == pytest.approx(config.length_m, abs=1e-9)
        assert road.width_m == config.width_m
        kappa = road.segment_curvatures_per_m
        arcs = kappa != 0.0
        radii = 1.0 / np.abs(kappa[arcs])
        assert np.all((radii >= 50.0 - 1e-9) & (radii <= 400.0 + 1e-9))
        turns = np.abs(kappa[arcs]) * road.segment_lengths_m[arcs]
        assert np.all(turns[:-1] >= math.pi / 12 - 1e-9) and np.all(turns <= math.pi / 2 + 1e-9)
        assert np.all(np.abs(road.heading_at(np.linspace(0, road.length_m, 2000))) <= math.pi / 2 + 1e-9)
        assert np.all(np.diff(road.median_xy(5.0)[:, 0]) >= -1e-9), (
            "heading within +-90 deg: never crosses itself"
        )
    shorter = random_road(17, length_m=500.0, width_m=10.0)
    assert shorter.length_m == pytest.approx(500.0) and shorter.width_m == 10.0


def test_median_xy_is_spaced_along_the_median() -> None:
    road = s_curve(60.0)
    points = road.median_xy(2.0)
    assert np.allclose(points[0], [0.0, 0.0]) and np.allclose(points[-1], road.point_at(road.length_m))
    chords = np.hypot(*np.diff(points, axis=0).T)
    assert np.all(chords[:-1] <= 2.0 + 1e-12) and np.all(chords[:-1] > 2.0 * 0.9999)


def test_s_curve_is_two_opposite_arcs_with_straights() -> None:
    road = s_curve(50.0, lead_in_m=80.0, lead_out_m=60.0)
    assert road.segment_curvatures_per_m.tolist() == [0.0, 0.02, -0.02, 0.0]
    assert road.length_m == pytest.approx(80.0 + 2 * 50.0 * math.pi / 2 + 60.0)
    assert road.heading_at(road.length_m) == pytest.approx(0.0, abs=1e-12)
    assert road.point_at(road.length_m)[1] == pytest.approx(2 * 50.0)


def test_a_single_highway_env_circular_lane_converts_exactly() -> None:
    from highway_env.road.lane import CircularLane

    lane = CircularLane([10.0, -5.0], 30.0, np.deg2rad(30), np.deg2rad(170), clockwise=True, width=4.0)
    road = from_highway_env(lane)
    assert road.segment_curvatures_per_m.tolist() == [1.0 / 30.0]
    assert road.length_m == pytest.approx(lane.length)
    s = np.linspace(0.0, lane.length, 40)
    expected = np.array([lane.position(x, 0.0) for x in s])
    assert np.allclose(road.point_at(s), expected, atol=1e-9)
    assert road.width_m == 4.0


def test_racetrack_converts_close_to_highway_env_and_is_drivable() -> None:
    import gymnasium as gym
    import highway_env  # noqa: F401

    from agents.scripted import LaneKeepingDriver

    road = from_highway_env("racetrack-v1")
    track = gym.make("racetrack-v1")
    track.reset(seed=0)
    network = track.unwrapped.road.network
    centre = []
    for _from, successors in network.graph.items():
        for lanes in successors.values():
            for f in np.linspace(0.0, 1.0, 60):
                centre.append(np.mean([lane.position(f * lane.length, 0.0) for lane in lanes], axis=0))
    track.close()
    s = road.project(np.column_stack([np.array(centre), np.zeros(len(centre))]))
    assert np.max(np.abs(s.lateral_offset_m)) < 0.3
    assert road.width_m == 10.0 and 300.0 < road.length_m < 400.0

    env = gym.make("HCSDriving-v0", road=road, speed_mps=8.0)
    driver = LaneKeepingDriver()
    obs, _ = env.reset(seed=0)
    for _ in range(3000):
        obs, _, terminated, truncated, info = env.step(driver.predict(obs)[0])
        if terminated or truncated:
            break
    assert info["end_reason"] == "road_end"


def test_bad_roads_are_rejected_with_a_clear_error() -> None:
    with pytest.raises(ValueError, match="lengths"):
        Road([10.0, -1.0], [0.0, 0.0], 8.0)
    with pytest.raises(ValueError, match="as many curvatures"):
        Road([10.0], [0.0, 0.1], 8.0)
    with pytest.raises(ValueError, match="half the road"):
        Road([10.0], [0.5], 8.0)
    with pytest.raises(ValueError, match="width"):
        Road([10.0], [0.0], 0.0)
    with pytest.raises(ValueError, match="format_version"):
        Road.from_spec({"segments": [[1.0, 0.0]]})
    with pytest.raises(ValueError, match="unknown road kind"):
        resolve_road("no-such-road")
    with pytest.raises(ValueError, match="unknown road kind"):
        resolve_road({"generator": "spiral"})
    with pytest.raises(ValueError, match="radius_range_m"):
        RandomRoadConfig(radius_range_m=(300.0, 100.0))
    with pytest.raises(ValueError, match="seed"):
        random_road(-1)
    with pytest.raises(ValueError, match="too short"):
        RandomRoadConfig(turn_angle_range_rad=(1e-5, 0.1), straight_range_m=(0.0, 10.0))
