"""stability_profile (Fig. 9): s-curve success maps are monotone for a scripted driver and saved as PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from agents.scripted import LaneKeepingDriver
from hcs_gym.evaluation import stability_profile

RADII_M = (20.0, 160.0)
SPEEDS_MPS = (10.0, 40.0)


def test_success_map_is_monotone_and_written_as_png(tmp_path: Path) -> None:
    png = tmp_path / "maps" / "stability.png"
    profile = stability_profile(LaneKeepingDriver(), RADII_M, SPEEDS_MPS, png_path=png, progress=False)
    assert profile.success_rate.shape == (len(SPEEDS_MPS), len(RADII_M))
    # wide and slow succeeds; tight and fast (40 m/s into a 20 m bend, 100 m to brake) fails
    assert profile.success[0, -1] and not profile.success[-1, 0]
    assert profile.end_reasons[-1, 0] in ("off_road", "spin_out")
    # monotone: never worse on a wider curve, never better from a higher speed
    assert (np.diff(profile.success_rate, axis=1) >= 0).all()
    assert (np.diff(profile.success_rate, axis=0) <= 0).all()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the table holds every episode: road indexes the radii, start speeds as asked
    table = profile.table
    assert list(table["road_name"]) == [f"s_curve R={r:g} m" for r in RADII_M for _ in SPEEDS_MPS]
    np.testing.assert_array_equal(table["start_speed_mps"], [10.0, 40.0, 10.0, 40.0])
    assert "R (m)" in profile.to_markdown()


@pytest.mark.parametrize(
    ("radii", "speeds", "message"),
    [
        ((3.0,), (10.0,), "radii_m"),  # not more than half the 8 m width
        ((40.0, 20.0), (10.0,), "increasing"),
        ((40.0,), (), "speeds_mps"),
        ((40.0,), (80.0,), "speeds_mps"),  # above the car's top speed
    ],
)
def test_bad_grids_are_rejected(radii: tuple[float, ...], speeds: tuple[float, ...], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        stability_profile(LaneKeepingDriver(), radii, speeds, progress=False)
