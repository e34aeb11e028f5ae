"""The HUD of the driver's view: speed, steering and gas/brake read-outs, caller lines, the map inset,
and a window's :class:`HudOverlay` (countdown, centred message, warning line, perturbation marker,
and a teacher's advice: ghost markers on the bars, its path, a notice and the live p(t) plot)."""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pygame

from hcs_gym.layout import FORCE_MAX_N, FORCE_MIN_N, STEER_LIMIT_RAD
from hcs_gym.render.palette import (
    ADVICE_COLOUR,
    BRAKE_COLOUR,
    CAR_MARKER_COLOUR,
    FINISH_COLOUR,
    GAS_COLOUR,
    HUD_PANEL_COLOUR,
    HUD_TEXT_COLOUR,
    HUD_TRACK_COLOUR,
    MAP_ROAD_COLOUR,
    PULSE_COLOUR,
    WARNING_PANEL_COLOUR,
    WARNING_TEXT_COLOUR,
    Colour,
)
from hcs_gym.render.scene import RoadScene

KMH_PER_MPS = 3.6
MPH_PER_MPS = 3600.0 / 1609.344


def _hud_font_path() -> str | None:
    """DejaVu Sans Mono as shipped with matplotlib (fixed-width digits, has '●', 'δ', '°'), else None.

    pygame's bundled freesansbold has no '●', the glyph a recorder shows next to "REC".
    """
    spec = importlib.util.find_spec("matplotlib")
    if spec is None or spec.origin is None:
        return None
    path = Path(spec.origin).parent / "mpl-data" / "fonts" / "ttf" / "DejaVuSansMono.ttf"
    return str(path) if path.is_file() else None


@dataclass(frozen=True)
class HudOverlay:
    """What a window shows over the driver's view besides its HUD lines."""

    countdown: str | None = None
    """Large text in the middle of the view ("3", "2", "1", "GO")."""
    message: tuple[str, ...] = ()
    """A centred panel: the first line large (e.g. "OFF ROAD"), the others below it."""
    warning: str | None = None
    """A line in warning colours under the caller lines (e.g. the drive runs slower than real time)."""
    pulse: tuple[float, float] | None = None
    """The perturbation active in the applied command (delta_rad, P_f_N): a marker over the read-outs."""
    ghost: tuple[float, float] | None = None
    """A teacher's advice (delta_rad, P_f_N): hollow markers on the steering and gas/brake bars."""
    path_world: np.ndarray | None = None
    """(K, 2) world points (m) of the teacher's path: drawn in the view and on the map."""
    notice: str | None = None
    """A second warning line (e.g. the state is far from the teacher's experience)."""
    p_history: tuple[float, ...] = ()
    """Recent values of p (eq. 39): a small plot above the read-outs."""
    p_threshold: float | None = None
    """The "learned" level of p, a dashed line in the plot."""


class Hud:
    """Speed, steering and gas/brake read-outs (bottom left), caller lines (top left), map box (top right).

    All parts are opaque (an alpha blend costs more than the whole road on a 24-bit canvas) and kept in
    the canvas's pixel format, so each is a plain copy.
    """

    def __init__(self, canvas: pygame.Surface) -> None:
        self._canvas_format = canvas
        width_px, height_px = canvas.get_size()
        self.scale = s = height_px / 540.0
        font_path = _hud_font_path()
        self._fonts = {
            size: pygame.font.Font(font_path, max(8, round(points * s)))
            for size, points in (("huge", 120), ("large", 30), ("medium", 16), ("small", 12))
        }
        self.margin = round(10 * s)
        self.panel_rect = pygame.Rect(
            self.margin, height_px - self.margin - round(148 * s), round(310 * s), round(148 * s)
        )
        side = round(190 * s)
        self.map_rect = pygame.Rect(width_px - side - self.margin, self.margin, side, side)
        inset = round(14 * s)
        bar_width = self.panel_rect.width - 4 * inset
        self.steer_bar = pygame.Rect(2 * inset, round(74 * s), bar_width, round(8 * s))
        self.force_bar = pygame.Rect(2 * inset, round(116 * s), bar_width, round(12 * s))
        self._text_cache: dict[tuple[str, str, Colour, Colour], pygame.Surface] = {}
        self._panel = self._static_panel()

    def _static_panel(self) -> pygame.Surface:
        """The panel's fixed parts: background, bar tracks, zero ticks and end labels."""
        panel = pygame.Surface(self.panel_rect.size, 0, self._canvas_format)
        panel.fill(HUD_PANEL_COLOUR)
        steer, force = self.steer_bar, self.force_bar
        for bar, zero_x in ((steer, steer.centerx), (force, self._force_zero_x())):
            pygame.draw.rect(panel, HUD_TRACK_COLOUR, bar)
            pygame.draw.line(panel, HUD_TEXT_COLOUR, (zero_x, bar.top - 3), (zero_x, bar.bottom + 2))
        gap = round(6 * self.scale)
        panel.blit(*self._label("L", midright=(steer.left - gap, steer.centery)))
        panel.blit(*self._label("R", midleft=(steer.right + gap, steer.centery)))
        panel.blit(*self._label("BRAKE", topleft=(force.left, force.bottom + 2)))
        panel.blit(*self._label("GAS", topright=(force.right, force.bottom + 2)))
        return panel

    def _label(self, text: str, **anchor: tuple[int, int]) -> tuple[pygame.Surface, pygame.Rect]:
        image = self._text("small", text)
        return image, image.get_rect(**anchor)

    def _force_zero_x(self) -> int:
        """Panel x of P_f = 0 on the gas/brake bar (brake gets 8000/12000 of its length)."""
        fraction = -FORCE_MIN_N / (FORCE_MAX_N - FORCE_MIN_N)
        return self.force_bar.left + round(fraction * self.force_bar.width)

    def _text(
        self, size: str, text: str, colour: Colour = HUD_TEXT_COLOUR, background: Colour = HUD_PANEL_COLOUR
    ) -> pygame.Surface:
        """Rendered text, cached (the cache is emptied when it grows past a few hundred entries)."""
        key = (size, text, colour, background)
        image = self._text_cache.get(key)
        if image is None:
            if len(self._text_cache) > 256:
                self._text_cache.clear()
            image = self._fonts[size].render(text, True, colour, background)
            image = image.convert(self._canvas_format)
            self._text_cache[key] = image
        return image

    def draw(
        self,
        canvas: pygame.Surface,
        speed_mps: float,
        steer_rad: float,
        force_N: float,
        lines: Sequence[str],
        overlay: HudOverlay | None = None,
    ) -> None:
        """Draw the read-outs, ``lines`` (top left) and ``overlay``."""
        self._draw_readouts(canvas, speed_mps, steer_rad, force_N)
        y = self._draw_lines(canvas, [(line, HUD_TEXT_COLOUR, HUD_PANEL_COLOUR) for line in lines])
        if overlay is None:
            return
        warnings = [text for text in (overlay.warning, overlay.notice) if text is not None]
        if warnings:
            boxed = [(text, WARNING_TEXT_COLOUR, WARNING_PANEL_COLOUR) for text in warnings]
            self._draw_lines(canvas, boxed, y)
        if overlay.ghost is not None:
            self._draw_ghost(canvas, *overlay.ghost)
        if overlay.p_history:
            self._draw_plot(canvas, overlay.p_history, overlay.p_threshold)
        if overlay.pulse is not None:
            self._draw_pulse(canvas, *overlay.pulse)
        if overlay.countdown is not None:
            self._draw_centred(canvas, self._text("huge", overlay.countdown), [])
        if overlay.message:
            title, *rest = overlay.message
            self._draw_centred(canvas, self._text("large", title), [self._text("medium", r) for r in rest])

    def _draw_readouts(
        self, canvas: pygame.Surface, speed_mps: float, steer_rad: float, force_N: float
    ) -> None:
        s = self.scale
        x0, y0 = self.panel_rect.topleft
        left = x0 + round(14 * s)
        canvas.blit(self._panel, (x0, y0))
        speed = self._text("large", f"{speed_mps * KMH_PER_MPS:5.1f} km/h")
        speed_rect = canvas.blit(speed, (left, y0 + round(8 * s)))
        mph = self._text("medium", f"{speed_mps * MPH_PER_MPS:5.1f} mph")
        canvas.blit(mph, mph.get_rect(bottomleft=(speed_rect.right + round(12 * s), speed_rect.bottom - 3)))
        steer_text = f"steer {np.degrees(steer_rad):+5.1f}°  {steer_rad:+.3f} rad"
        canvas.blit(self._text("medium", steer_text), (left, y0 + round(50 * s)))
        # steering: + is to the left (counter-clockwise), so the marker moves left of centre
        steer = self.steer_bar.move(x0, y0)
        fraction = float(np.clip(steer_rad / STEER_LIMIT_RAD, -1.0, 1.0))
        marker_x = steer.centerx - round(fraction * 0.5 * steer.width)
        pygame.draw.rect(canvas, CAR_MARKER_COLOUR, (marker_x - 3, steer.top - 3, 6, steer.height + 6))
        canvas.blit(self._text("medium", f"gas/brake  P_f {force_N:+6.0f} N"), (left, y0 + round(92 * s)))
        # gas/brake: P_f over [FORCE_MIN_N, FORCE_MAX_N], filled from zero
        force = self.force_bar.move(x0, y0)
        zero_x = x0 + self._force_zero_x()
        clipped = float(np.clip(force_N, FORCE_MIN_N, FORCE_MAX_N))
        if clipped > 0:
            length = round(clipped / FORCE_MAX_N * (force.right - zero_x))
            pygame.draw.rect(canvas, GAS_COLOUR, (zero_x, force.top, length, force.height))
        elif clipped < 0:
            length = round(clipped / FORCE_MIN_N * (zero_x - force.left))
            pygame.draw.rect(canvas, BRAKE_COLOUR, (zero_x - length, force.top, length, force.height))

    def _draw_ghost(self, canvas: pygame.Surface, steer_rad: float, force_N: float) -> None:
        """The advice as hollow markers on the steering and gas/brake bars."""
        x0, y0 = self.panel_rect.topleft
        steer, force = self.steer_bar.move(x0, y0), self.force_bar.move(x0, y0)
        fraction = float(np.clip(steer_rad / STEER_LIMIT_RAD, -1.0, 1.0))
        steer_x = steer.centerx - round(fraction * 0.5 * steer.width)
        pygame.draw.rect(canvas, ADVICE_COLOUR, (steer_x - 5, steer.top - 5, 10, steer.height + 10), 2)
        zero_x = x0 + self._force_zero_x()
        clipped = float(np.clip(force_N, FORCE_MIN_N, FORCE_MAX_N))
        span = (force.right - zero_x) / FORCE_MAX_N if clipped >= 0 else (zero_x - force.left) / -FORCE_MIN_N
        force_x = zero_x + round(clipped * span)
        pygame.draw.rect(canvas, ADVICE_COLOUR, (force_x - 5, force.top - 5, 10, force.height + 10), 2)

    def _draw_plot(self, canvas: pygame.Surface, values: Sequence[float], threshold: float | None) -> None:
        """p (eq. 39) over its recent values above the read-outs; y from 0 to max(1.2 x threshold, p)."""
        s = self.scale
        box = pygame.Rect(0, 0, self.panel_rect.width, round(70 * s))
        box.bottomleft = (self.panel_rect.left, self.panel_rect.top - round(40 * s))
        canvas.fill(HUD_PANEL_COLOUR, box)
        pygame.draw.rect(canvas, HUD_TRACK_COLOUR, box, 1)
        top = max(max(values), 1.2 * threshold if threshold is not None else 0.0, 1e-9)
        inner = box.inflate(-round(8 * s), -round(8 * s))

        def row(value: float) -> int:
            return inner.bottom - round(min(value / top, 1.0) * inner.height)

        if threshold is not None:
            for x in range(inner.left, inner.right, 8):
                pygame.draw.line(canvas, HUD_TEXT_COLOUR, (x, row(threshold)), (x + 3, row(threshold)))
        if len(values) > 1:
            xs = np.linspace(inner.left, inner.right, len(values))
            points = [(float(x), float(row(v))) for x, v in zip(xs, values, strict=True)]
            pygame.draw.lines(canvas, ADVICE_COLOUR, False, points, 2)
        level = "" if threshold is None else f" / {threshold:.3f}"
        label = self._text("small", f"p {values[-1]:.3f}{level}")
        canvas.blit(label, (inner.left + 2, inner.top))

    def _draw_lines(
        self, canvas: pygame.Surface, lines: Sequence[tuple[str, Colour, Colour]], y: int = -1
    ) -> int:
        """Boxed lines (text, colour, background) down the left edge from ``y`` (-1: the top); the next y."""
        s = self.scale
        y = self.margin if y < 0 else y
        for line, colour, background in lines:
            image = self._text("medium", line, colour, background)
            box = image.get_rect(topleft=(self.margin, y)).inflate(round(12 * s), round(6 * s))
            box.topleft = (self.margin, y)
            canvas.fill(background, box)
            canvas.blit(image, image.get_rect(center=box.center))
            y = box.bottom + round(4 * s)
        return y

    def _draw_centred(
        self, canvas: pygame.Surface, title: pygame.Surface, rest: Sequence[pygame.Surface]
    ) -> None:
        """One panel in the middle of the road view: ``title`` centred, ``rest`` below it as a left-aligned
        block (a table keeps its columns)."""
        gap = round(6 * self.scale)
        images = [title, *rest]
        block_width = max((image.get_width() for image in rest), default=0)
        width = max(title.get_width(), block_width) + 4 * gap
        height = sum(image.get_height() for image in images) + gap * (len(images) + 3)
        panel = pygame.Rect(0, 0, width, height)
        panel.center = (canvas.get_width() // 2, round(0.45 * canvas.get_height()))
        if panel.colliderect(self.map_rect):  # below the map, not over it
            panel.top = self.map_rect.bottom + self.margin
        canvas.fill(HUD_PANEL_COLOUR, panel)
        canvas.blit(title, title.get_rect(midtop=(panel.centerx, panel.top + 2 * gap)))
        y = panel.top + 3 * gap + title.get_height()
        for image in rest:
            canvas.blit(image, (panel.centerx - block_width // 2, y))
            y += image.get_height() + gap

    def _draw_pulse(self, canvas: pygame.Surface, steer_rad: float, force_N: float) -> None:
        """The perturbation marker: an outlined read-out panel and a label above it with the pulse."""
        s = self.scale
        pygame.draw.rect(
            canvas, PULSE_COLOUR, self.panel_rect.inflate(round(6 * s), round(6 * s)), round(3 * s)
        )
        image = self._text(
            "medium", f"PULSE  δ {steer_rad:+.3f} rad  P_f {force_N:+5.0f} N", HUD_PANEL_COLOUR, PULSE_COLOUR
        )
        box = image.get_rect().inflate(round(12 * s), round(6 * s))
        box.bottomleft = (self.panel_rect.left, self.panel_rect.top - round(8 * s))
        canvas.fill(PULSE_COLOUR, box)
        canvas.blit(image, image.get_rect(center=box.center))


class MapInset:
    """North-up map of the whole road fitted into a square, with the car drawn on it each frame."""

    def __init__(self, scene: RoadScene, rect: pygame.Rect, canvas: pygame.Surface) -> None:
        self.rect = rect
        margin = 0.08 * rect.width
        low, high = scene.points.min(axis=0), scene.points.max(axis=0)
        extent = max(float((high - low).max()), 1e-9)
        self.scale = (rect.width - 2 * margin) / extent
        self.centre_m = 0.5 * (low + high)
        self.picture = pygame.Surface(rect.size, 0, canvas)
        self.picture.fill(HUD_PANEL_COLOUR)
        pygame.draw.rect(self.picture, HUD_TRACK_COLOUR, self.picture.get_rect(), 1)
        stride = max(1, len(scene.points) // 2000)  # a map needs no more vertices than that
        outline = (self.to_map(scene.points[::stride]) - np.array(rect.topleft)).tolist()
        line_px = max(3, round(scene.width_m * self.scale))
        pygame.draw.lines(self.picture, MAP_ROAD_COLOUR, False, outline, line_px)
        for point, colour in ((outline[0], GAS_COLOUR), (outline[-1], FINISH_COLOUR)):
            pygame.draw.circle(self.picture, colour, point, line_px + 1)

    def to_map(self, points_world: np.ndarray) -> np.ndarray:
        """World points (..., 2) -> canvas pixels (..., 2), world +y up."""
        relative = (points_world - self.centre_m) * self.scale
        return np.array(self.rect.center) + np.stack([relative[..., 0], -relative[..., 1]], axis=-1)

    def draw(self, canvas: pygame.Surface, pose: np.ndarray, path_world: np.ndarray | None = None) -> None:
        """The map, ``path_world`` (K, 2) on it if given, and the car."""
        canvas.blit(self.picture, self.rect)
        if path_world is not None and len(path_world) > 1:
            pygame.draw.lines(canvas, ADVICE_COLOUR, False, self.to_map(path_world).tolist(), 2)
        size = 0.07 * self.rect.width
        heading = np.array([np.cos(pose[2]), -np.sin(pose[2])])  # screen rows grow downwards
        side = np.array([-heading[1], heading[0]])
        centre = self.to_map(pose[:2])
        triangle = np.array([heading, -0.6 * heading + 0.6 * side, -0.6 * heading - 0.6 * side])
        outline = (centre + size * triangle).tolist()
        pygame.draw.polygon(canvas, CAR_MARKER_COLOUR, outline)
        pygame.draw.polygon(canvas, HUD_PANEL_COLOUR, outline, 1)
