"""Hand-made road shapes: Fig. 9's s-curve."""

from __future__ import annotations

import math

from hcs_gym.limits import check_length_m
from hcs_gym.road.geometry import Road


def s_curve(
    radius_m: float,
    turn_angle_rad: float = 0.5 * math.pi,
    lead_in_m: float = 100.0,
    lead_out_m: float = 100.0,
    width_m: float = 8.0,
) -> Road:
    """Fig. 9's s-curve: a straight lead-in, a left arc and a right arc of radius R, a straight lead-out.

    Radius, each arc's length, lead-in and lead-out are at most 100 km (:mod:`hcs_gym.limits`)."""
    for name, value, low in (("radius_m", radius_m, 0.5 * width_m), ("turn_angle_rad", turn_angle_rad, 0.0)):
        if not (math.isfinite(value) and value > low):
            raise ValueError(f"s_curve {name} must be finite and > {low:g}, got {value!r}")
    if not (0.0 <= lead_in_m < math.inf and 0.0 <= lead_out_m < math.inf):
        raise ValueError(
            f"s_curve lead_in_m and lead_out_m must be finite and >= 0, got {lead_in_m}, {lead_out_m}"
        )
    for name, value in (
        ("radius_m", radius_m),
        ("arc length radius_m * turn_angle_rad", radius_m * turn_angle_rad),
        ("lead_in_m", lead_in_m),
        ("lead_out_m", lead_out_m),
    ):
        check_length_m(value, f"s_curve {name}")
    segments = [
        (lead_in_m, 0.0),
        (radius_m * turn_angle_rad, 1.0 / radius_m),
        (radius_m * turn_angle_rad, -1.0 / radius_m),
        (lead_out_m, 0.0),
    ]
    segments = [seg for seg in segments if seg[0] > 0.0]
    source = {
        "generator": "s_curve",
        "radius_m": radius_m,
        "turn_angle_rad": turn_angle_rad,
        "lead_in_m": lead_in_m,
        "lead_out_m": lead_out_m,
        "width_m": width_m,
    }
    return Road([s[0] for s in segments], [s[1] for s in segments], width_m, source=source)
