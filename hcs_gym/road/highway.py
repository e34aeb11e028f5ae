"""Roads from highway-env: its lanes, road networks and tracks (e.g. ``racetrack-v1``) as a Road."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from hcs_gym.road.geometry import Road
from hcs_gym.road.projection import wrap_angle


def _highway_edges(source: Any, start_edge: tuple[str, str] | None) -> tuple[list[list[Any]], str]:
    """Ordered lists of parallel highway-env lanes, one list per edge, and a label for the source."""
    from highway_env.road.lane import AbstractLane
    from highway_env.road.road import RoadNetwork

    label = type(source).__name__
    if isinstance(source, str):
        import gymnasium as gym
        import highway_env  # noqa: F401  (registers the highway-env ids)

        env = gym.make(source)
        try:
            env.reset(seed=0)
            network = env.unwrapped.road.network
        finally:
            env.close()
        label, source = source, network
    elif hasattr(source, "unwrapped") and hasattr(source.unwrapped, "road"):
        if source.unwrapped.road is None:
            raise ValueError("from_highway_env: reset the highway-env env first (it has no road yet)")
        source = source.unwrapped.road.network
    if isinstance(source, AbstractLane):
        return [[source]], label
    if isinstance(source, RoadNetwork):
        graph = source.graph
        if not graph:
            raise ValueError("from_highway_env: the road network has no lanes")
        node = start_edge[0] if start_edge else next(iter(graph))
        target = start_edge[1] if start_edge else next(iter(graph[node]))
        if target not in graph.get(node, {}):
            raise ValueError(f"from_highway_env: no edge {node!r} -> {target!r} in the network")
        edges, seen = [], set()
        while (node, target) not in seen:
            seen.add((node, target))
            edges.append(list(graph[node][target]))
            successors = graph.get(target, {})
            if not successors:
                break
            node, target = target, next(iter(successors))
        return edges, label
    if isinstance(source, Sequence) and source and all(isinstance(lane, AbstractLane) for lane in source):
        return [[lane] for lane in source], label
    raise ValueError(
        "from_highway_env: source must be a highway-env env id, env, RoadNetwork, lane or list of lanes, "
        f"got {type(source).__name__}"
    )


def _edge_samples(lanes: Sequence[Any], spacing_m: float, last: bool) -> tuple[np.ndarray, ...]:
    """Median samples of one edge: mean of the lanes' centre lines at equal fractions of their length."""
    from highway_env.road.lane import CircularLane, StraightLane

    n = max(2, math.ceil(np.mean([lane.length for lane in lanes]) / spacing_m))
    fractions = np.linspace(0.0, 1.0, n + 1)[: None if last else -1]
    points = np.zeros((fractions.size, 2))
    tangents = np.zeros((fractions.size, 2))
    for lane in lanes:
        for k, f in enumerate(fractions):
            points[k] += lane.position(f * lane.length, 0.0)
            heading = lane.heading_at(f * lane.length)
            tangents[k] += (math.cos(heading), math.sin(heading))
    points /= len(lanes)
    headings = np.arctan2(tangents[:, 1], tangents[:, 0])
    if all(type(lane) is StraightLane for lane in lanes):
        curvature = np.zeros(fractions.size)
    elif all(type(lane) is CircularLane for lane in lanes) and len({lane.direction for lane in lanes}) == 1:
        curvature = np.full(fractions.size, lanes[0].direction / np.mean([lane.radius for lane in lanes]))
    else:
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
        curvature = np.gradient(np.unwrap(headings), arc)
    return points, headings, curvature


def from_highway_env(
    source: Any,
    lane: int | None = None,
    start_edge: tuple[str, str] | None = None,
    width_m: float | None = None,
    piece_length_m: float = 1.0,
    settle_length_m: float = 5.0,
) -> Road:
    """Convert highway-env lanes into a Road.

    ``source``: a highway-env env id (e.g. ``"racetrack-v1"``; the env is made and reset with seed 0),
    an env, its ``RoadNetwork`` (edges followed from ``start_edge``, default the first, through each
    node's first successor until an edge repeats - one lap of a closed track), a lane or a list of
    lanes in driving order. ``lane=None`` takes the median of the whole carriageway (the mean of the
    parallel lanes' centre lines) and the sum of their widths; ``lane=k`` the k-th lane's centre line
    and width. ``width_m`` overrides the width.

    highway-env's hand-drawn tracks do not join exactly (racetrack-v1's lanes meet with gaps of up to
    0.35 m and kinks of 1-2 degrees), so the road is *fitted*: pieces of ``piece_length_m`` whose
    curvature is the lanes' own (0 or +-1/radius for straight and circular lanes, finite differences
    otherwise) plus a critically damped correction towards the lanes' centre line with distance
    constant ``settle_length_m``; equal consecutive curvatures are merged. The result is tangent-
    continuous; a single straight or circular lane converts to one exact segment, and on racetrack-v1
    the road stays within 0.25 m of highway-env's lane centres (median 4 cm). highway-env's
    coordinates are kept as they are (its screen draws y downwards, so plots of ours show its tracks
    mirrored).
    """
    edges, label = _highway_edges(source, start_edge)
    if lane is not None and any(lane >= len(edge) or lane < -len(edge) for edge in edges):
        raise ValueError(
            f"from_highway_env: lane {lane} does not exist on every edge ({[len(e) for e in edges]} lanes)"
        )
    selected = [edge if lane is None else [edge[lane]] for edge in edges]
    samples = [_edge_samples(lanes, 0.5, k == len(selected) - 1) for k, lanes in enumerate(selected)]
    points = np.concatenate([s[0] for s in samples])
    headings = np.concatenate([s[1] for s in samples])
    curvatures = np.concatenate([s[2] for s in samples])
    width = float(width_m) if width_m is not None else float(sum(ln.width_at(0.0) for ln in selected[0]))
    lengths, kappas = _fit_arc_chain(points, headings, curvatures, piece_length_m, settle_length_m)
    start = (points[0, 0], points[0, 1], headings[0])
    source_spec = {
        "generator": "from_highway_env",
        "source": label,
        "lane": lane,
        "start_edge": list(start_edge) if start_edge else None,
    }
    return Road(lengths, kappas, width, start, source=source_spec)


def _fit_arc_chain(
    points: np.ndarray, headings: np.ndarray, curvatures: np.ndarray, piece_m: float, settle_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Tangent-continuous arc chain following target samples (see :func:`from_highway_env`)."""
    chords = np.hypot(*np.diff(points, axis=0).T)
    to_end = np.concatenate([np.cumsum(chords[::-1])[::-1], [0.0]])  # target length left from sample i
    target_length = float(to_end[0])
    x, y, psi = float(points[0, 0]), float(points[0, 1]), float(headings[0])
    i = 0
    last = points.shape[0] - 1
    lengths: list[float] = []
    kappas: list[float] = []
    travelled = 0.0
    while True:
        # nearest target sample in a window ahead of the previous one
        window = slice(max(i - 2, 0), min(i + 12, last) + 1)
        i = window.start + int(np.argmin(np.hypot(points[window, 0] - x, points[window, 1] - y)))
        c, s = math.cos(headings[i]), math.sin(headings[i])
        dx, dy = x - points[i, 0], y - points[i, 1]
        along = dx * c + dy * s
        # offset and heading error relative to the target curve near sample i (second order in along)
        offset = dy * c - dx * s - 0.5 * curvatures[i] * along * along
        remaining = to_end[i] - along
        if remaining <= 1e-6 or travelled > 2.0 * target_length + 100.0:
            break
        err_heading = float(wrap_angle(psi - headings[i] - curvatures[i] * along))
        kappa = curvatures[i] - 2.0 * err_heading / settle_m - offset / settle_m**2
        if abs(kappa - curvatures[i]) < 1e-6:  # within 25 um and 2.5 urad: keep the lanes' own curvature
            kappa = float(curvatures[i])
        step = min(piece_m, remaining)
        if kappas and kappa == kappas[-1]:
            lengths[-1] += step
        else:
            lengths.append(step)
            kappas.append(kappa)
        if kappa == 0.0:
            x, y = x + step * math.cos(psi), y + step * math.sin(psi)
        else:
            x += (math.sin(psi + kappa * step) - math.sin(psi)) / kappa
            y -= (math.cos(psi + kappa * step) - math.cos(psi)) / kappa
            psi += kappa * step
        travelled += step
    return np.asarray(lengths), np.asarray(kappas)


@functools.lru_cache(maxsize=8)
def highway_env_road(env_id: str) -> Road:
    """from_highway_env(env_id), converted once per process (Roads are immutable)."""
    return from_highway_env(env_id)
