"""The road as drawn, prepared once per road: median polyline, vertex normals, culling chunks, level of
detail, the median's dashes and the finish bar."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter1d

from hcs_gym.render.camera import PerspectiveCamera
from hcs_gym.render.palette import FINISH_COLOUR, MEDIAN_COLOUR, Colour

# scene geometry (see hcs_gym.render's docstring for the reasons)
MARKING_WIDTH_M = 0.15
DASH_LENGTH_M = 3.0
DASH_PERIOD_M = 9.0
FINISH_LENGTH_M = 1.0
CHUNK_POINTS = 32
LOD_LEVELS = 7
LOD_TOLERANCE_PX = 0.25


def _vertex_normals(points: np.ndarray) -> np.ndarray:
    """Unit left normals (M, 2) at polyline vertices: normal to the bisector of the adjacent segments."""
    segments = np.diff(points, axis=0)
    segments /= np.linalg.norm(segments, axis=1, keepdims=True)
    tangents = np.empty_like(points)
    tangents[0], tangents[-1] = segments[0], segments[-1]
    tangents[1:-1] = segments[:-1] + segments[1:]
    reversal = np.linalg.norm(tangents, axis=1) < 1e-9  # a cusp: keep the outgoing segment's direction
    tangents[1:-1][reversal[1:-1]] = segments[1:][reversal[1:-1]]
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    return np.column_stack([-tangents[:, 1], tangents[:, 0]])


def _interpolate_polyline(
    points: np.ndarray, normals: np.ndarray, arc_m: np.ndarray, at_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Points and unit normals at arc lengths ``at_m`` (any shape) along the polyline."""
    xy = np.stack([np.interp(at_m, arc_m, points[:, k]) for k in range(2)], axis=-1)
    nn = np.stack([np.interp(at_m, arc_m, normals[:, k]) for k in range(2)], axis=-1)
    return xy, nn / np.linalg.norm(nn, axis=-1, keepdims=True)


@dataclass(frozen=True)
class TransverseMarkings:
    """Short painted strips (dashes, the finish bar): centre polylines (k, n, 2), unit normals (k, n, 2),
    half-width, and the chunks (k, 2) holding each strip's two ends (it is drawn if either is visible)."""

    centres: np.ndarray
    normals: np.ndarray
    half_width_m: float
    chunk: np.ndarray
    colour: Colour


class RoadScene:
    """The road as drawn: median polyline, vertex normals, culling chunks, dashes and finish bar."""

    def __init__(self, median_xy: np.ndarray, width_m: float) -> None:
        step = np.linalg.norm(np.diff(median_xy, axis=0), axis=1)
        points = np.concatenate([median_xy[:1], median_xy[1:][step > 0.0]])  # drop repeated points
        if len(points) < 2:
            raise ValueError("set_road: median_xy must hold at least two distinct points")
        self.points = points
        self.width_m = float(width_m)
        self.normals = _vertex_normals(points)
        self.arc_m = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        self.spacing_m = self.arc_m[-1] / (len(points) - 1)
        self.index = np.arange(len(points))
        self.chunk_starts = np.arange(0, len(points) - 1, CHUNK_POINTS)
        self.chunk_centres, self.chunk_radii = self._chunk_circles()
        self.lod_curvature = self._lod_curvatures()
        self.lod_chord_sq_m2 = (2.0 ** np.arange(1, LOD_LEVELS + 1) * self.spacing_m) ** 2
        self.markings = (self._dashes(), self._finish_bar())

    def _chunk_circles(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounding circles of the chunks [start, start + CHUNK_POINTS] (end included), road width added."""
        count = len(self.points)
        ends = np.minimum(self.chunk_starts + CHUNK_POINTS, count - 1)
        pad = np.minimum(self.chunk_starts[:, None] + np.arange(CHUNK_POINTS + 1), ends[:, None])
        members = self.points[pad]  # (J, CHUNK_POINTS + 1, 2), the last point repeated in a short chunk
        centres = 0.5 * (members.min(axis=1) + members.max(axis=1))
        radii = np.linalg.norm(members - centres[:, None], axis=2).max(axis=1)
        return centres, radii + 0.5 * self.width_m + MARKING_WIDTH_M

    def chunk_of_arc(self, arc_m: np.ndarray) -> np.ndarray:
        """Chunk id holding each arc length."""
        vertex = np.clip(np.searchsorted(self.arc_m, arc_m, side="right") - 1, 0, len(self.points) - 2)
        return vertex // CHUNK_POINTS

    def _dashes(self) -> TransverseMarkings:
        """Median dashes [k P, k P + D] (three points each, so curved dashes bend) along the whole road."""
        starts = np.arange(0.0, self.arc_m[-1] - 1e-9, DASH_PERIOD_M)
        along = starts[:, None] + np.array([0.0, 0.5, 1.0]) * DASH_LENGTH_M
        along = np.minimum(along, self.arc_m[-1])
        centres, normals = _interpolate_polyline(self.points, self.normals, self.arc_m, along)
        chunks = self.chunk_of_arc(along[:, [0, -1]])
        return TransverseMarkings(centres, normals, 0.5 * MARKING_WIDTH_M, chunks, MEDIAN_COLOUR)

    def _finish_bar(self) -> TransverseMarkings:
        """A bar across the road over its last FINISH_LENGTH_M (its centre line runs right edge -> left)."""
        at = np.array([max(self.arc_m[-1] - 0.5 * FINISH_LENGTH_M, 0.0)])
        centre, normal = _interpolate_polyline(self.points, self.normals, self.arc_m, at)
        half = 0.5 * self.width_m * normal
        centres = np.stack([centre - half, centre + half], axis=1)  # (1, 2, 2)
        tangent = np.column_stack([normal[:, 1], -normal[:, 0]])  # the bar's "normal" is the road tangent
        return TransverseMarkings(
            centres,
            np.repeat(tangent[:, None], 2, axis=1),
            0.5 * FINISH_LENGTH_M,
            self.chunk_of_arc(np.repeat(at[:, None], 2, axis=1)),
            FINISH_COLOUR,
        )

    def visible_runs(self, camera: PerspectiveCamera, pose: np.ndarray) -> tuple[np.ndarray, list[range]]:
        """Chunk visibility (J,) and the index ranges (end included) of consecutive visible chunks."""
        outside = camera.outside_planes(camera.to_camera(self.chunk_centres, pose), self.chunk_radii)
        visible = ~outside.any(axis=0)
        ids = np.flatnonzero(visible)
        if len(ids) == 0:
            return visible, []
        breaks = np.flatnonzero(np.diff(ids) > 1)
        first = np.concatenate([[ids[0]], ids[breaks + 1]])
        last = np.concatenate([ids[breaks], [ids[-1]]])
        count = len(self.points)
        runs = [
            range(self.chunk_starts[a], min(self.chunk_starts[b] + CHUNK_POINTS, count - 1) + 1)
            for a, b in zip(first, last, strict=True)
        ]
        return visible, runs

    def _lod_curvatures(self) -> np.ndarray:
        """(LOD_LEVELS, M): the largest curvature (1/m) within +-2^k vertices of each vertex, k = 1.."""
        headings = np.unwrap(np.arctan2(*np.diff(self.points, axis=0).T[::-1]))
        curvature = np.zeros(len(self.points))
        curvature[1:-1] = np.abs(np.diff(headings)) / self.spacing_m
        return np.stack(
            [maximum_filter1d(curvature, size=2 * 2**k + 1, mode="nearest") for k in range(1, LOD_LEVELS + 1)]
        )

    def drawn_vertices(
        self, run: range, median_camera: np.ndarray, camera: PerspectiveCamera, margin_m: float
    ) -> np.ndarray:
        """Indices into the run of the vertices to draw this frame.

        Vertex i is kept when it is a multiple of its stride 2^k, the longest whose chord's sagitta
        (2^k ds)^2 kappa / 8 over the local curvature stays below ``LOD_TOLERANCE_PX`` at the vertex's
        depth: straights keep a vertex every 2^LOD_LEVELS, far bends few, near bends all. Then a
        vertex is dropped where it and both its neighbours lie more than ``margin_m`` (the widest
        strip's half-width) beyond one frustum plane: the triangle it removes from any strip is
        outside that convex half-plane, so the visible image is exactly unchanged.
        """
        index = self.index[run.start : run.stop]
        depth = np.maximum(median_camera[:, 0], camera.near_m)
        tolerance_m = LOD_TOLERANCE_PX * depth / camera.focal_px
        sagitta_m = self.lod_chord_sq_m2[:, None] * self.lod_curvature[:, run.start : run.stop] / 8.0
        stride = np.left_shift(1, (sagitta_m <= tolerance_m).sum(axis=0))
        keep = index % stride == 0
        keep[0] = keep[-1] = True
        kept = np.flatnonzero(keep)
        outside = camera.outside_planes(median_camera[kept], margin_m)
        hidden = (outside[:, :-2] & outside[:, 1:-1] & outside[:, 2:]).any(axis=0)
        return kept[np.concatenate([[True], ~hidden, [True]])] if len(kept) > 2 else kept
