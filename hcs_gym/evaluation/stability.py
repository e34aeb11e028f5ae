"""Stability profiles (the article's Fig. 9): s-curves of varying radius entered at varying speed.

"Each control strategy model is asked to steer through s-curves of various radii and different
initial velocities" (Future Work, Fig. 9). For every radius R in ``radii_m`` and start speed v in
``speeds_mps``, :func:`stability_profile` drives the policy on :func:`hcs_gym.road.s_curve` (R): a
straight lead-in (default 100 m, the preview horizon: the bend is in sight from the start), a left
and a right arc of radius R sweeping ``turn_angle_rad`` each (default 90 degrees), a straight lead-out
(100 m) - starting on the median at v. Success is completing the s-curve (``end_reason ==
"road_end"``); leaving the road, spinning out, running out of time or NaN commands are failures.
The policy controls its speed after the start, as in the article, so a driver that brakes for the
bend in time succeeds: the map measures the whole strategy, not cornering at a fixed speed.

The episodes run like :func:`hcs_gym.evaluation.evaluate`'s (batched, parallel through joblib or Ray
with the same ``n_jobs`` / ``backend`` / ``policy_factory`` arguments; on a Ray cluster
``with ray_session("auto"): stability_profile(..., backend="ray")``), with several ``seeds`` the
map holds success rates. :meth:`StabilityProfile.plot` draws the Fig. 9-style heatmap - radius on
the x axis, start speed on the y axis, green where the s-curve is completed - with each cell's
dominant end reason written in it.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hcs_gym.checks import check_seeds
from hcs_gym.evaluation.criteria import CriteriaSettings
from hcs_gym.evaluation.parallel import prepare, resolve_env_kwargs
from hcs_gym.evaluation.policy_runs import DEFAULT_BATCH_SIZE, evaluate_episodes
from hcs_gym.evaluation.table import EvaluationTable, markdown_table
from hcs_gym.road import s_curve

_ABBREVIATIONS = {
    "road_end": "ok",
    "off_road": "off",
    "spin_out": "spin",
    "time_limit": "time",
    "invalid_action": "nan",
}


@dataclass(frozen=True, eq=False)
class StabilityProfile:
    """Success over an s-curve grid. ``success_rate[i, j]``: share of seeds completing radius
    ``radii_m[j]`` from speed ``speeds_mps[i]``; ``end_reasons[i, j]``: the dominant end reason there;
    ``table``: every episode's criteria (its ``road`` column indexes ``radii_m``)."""

    radii_m: np.ndarray
    speeds_mps: np.ndarray
    success_rate: np.ndarray
    end_reasons: np.ndarray
    table: EvaluationTable

    @property
    def success(self) -> np.ndarray:
        """(speeds, radii) bool: completed by every seed."""
        return self.success_rate == 1.0

    def to_markdown(self) -> str:
        """The success map as a Markdown grid (rows: start speed, columns: radius)."""
        names = ["v0 (m/s) \\ R (m)", *(f"{r:g}" for r in self.radii_m)]
        cells = [
            [f"{v:g}", *(f"{rate:.2g} {reason}" for rate, reason in zip(rates, reasons, strict=True))]
            for v, rates, reasons in zip(self.speeds_mps, self.success_rate, self.end_reasons, strict=True)
        ]
        return markdown_table(names, cells)

    def plot(self, path: str | Path | None = None, title: str | None = None) -> Any:
        """The Fig. 9-style heatmap (a matplotlib Figure, Agg); saved as PNG when ``path`` is given."""
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        n_speeds, n_radii = self.success_rate.shape
        fig, ax = plt.subplots(figsize=(1.2 + 0.75 * n_radii, 1.0 + 0.55 * n_speeds), layout="constrained")
        image = ax.imshow(self.success_rate, origin="lower", cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
        for i in range(n_speeds):
            for j in range(n_radii):
                reason = self.end_reasons[i, j]
                ax.text(j, i, _ABBREVIATIONS.get(reason, reason), ha="center", va="center", fontsize=8)
        ax.set_xticks(range(n_radii), [f"{r:g}" for r in self.radii_m])
        ax.set_yticks(range(n_speeds), [f"{v:g}" for v in self.speeds_mps])
        ax.set_xlabel("s-curve radius R (m)")
        ax.set_ylabel("initial speed (m/s)")
        ax.set_title(title or "stability profile: s-curve completed")
        fig.colorbar(image, ax=ax, label="success rate")
        if path is not None:
            path = Path(path)
            path.parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(path, dpi=120)
            plt.close(fig)
        return fig


def _grid(values: Sequence[float], name: str, low: float, high: float, low_open: bool) -> np.ndarray:
    """A strictly increasing 1-D grid of finite values within the bounds, else ValueError."""
    array = np.array(values, dtype=np.float64).reshape(-1)
    above = array > low if low_open else array >= low
    if array.size == 0 or not np.isfinite(array).all() or not (above & (array <= high)).all():
        bounds = f"{'(' if low_open else '['}{low:g}, {high:g}]"
        raise ValueError(f"{name} must be one or more finite values in {bounds}, got {values!r}")
    if array.size > 1 and not (np.diff(array) > 0).all():
        raise ValueError(f"{name} must be strictly increasing, got {values!r}")
    return array


def stability_profile(
    policy: Any = None,
    radii_m: Sequence[float] = (),
    speeds_mps: Sequence[float] = (),
    *,
    policy_factory: Callable[[], Any] | None = None,
    seeds: Sequence[int] = (0,),
    turn_angle_rad: float = 0.5 * math.pi,
    lead_in_m: float = 100.0,
    lead_out_m: float = 100.0,
    width_m: float = 8.0,
    png_path: str | Path | None = None,
    title: str | None = None,
    criteria: CriteriaSettings | None = None,
    n_jobs: int | None = None,
    backend: str | None = None,
    batch_size: int = DEFAULT_BATCH_SIZE,
    batched: bool | None = None,
    deterministic: bool = True,
    env_kwargs: Mapping[str, Any] | None = None,
    progress: bool = True,
) -> StabilityProfile:
    """Drive the s-curve of every radius in ``radii_m`` (strictly increasing, m, > width / 2) from
    every start speed in ``speeds_mps`` (strictly increasing, m/s) once per seed; the success map,
    also written as a PNG heatmap to ``png_path`` when given. ``turn_angle_rad``, ``lead_in_m``,
    ``lead_out_m``, ``width_m`` shape the s-curve (:func:`hcs_gym.road.s_curve`); the other arguments
    are :func:`hcs_gym.evaluation.evaluate`'s (``policy`` or a zero-argument ``policy_factory``)."""
    radii = _grid(radii_m, "radii_m", 0.5 * width_m, math.inf, low_open=True)
    top_speed = resolve_env_kwargs(env_kwargs)[1].vehicle.top_speed_mps()
    speeds = _grid(speeds_mps, "speeds_mps", 0.0, top_speed, low_open=False)
    seeds = check_seeds(seeds)
    roads = [s_curve(float(r), turn_angle_rad, lead_in_m, lead_out_m, width_m) for r in radii]
    request = prepare(policy, policy_factory, roads, seeds, list(speeds), env_kwargs)
    table = evaluate_episodes(
        request.source,
        request.episodes,
        request.env_kwargs,
        criteria=criteria or CriteriaSettings(),
        n_jobs=n_jobs,
        backend=backend,
        batch_size=batch_size,
        batched=batched,
        deterministic=deterministic,
        progress=progress,
        desc="stability",
    )
    shape = (len(seeds), len(radii), len(speeds))  # episode order: seed, road, speed
    completed = table["completed"].reshape(shape)
    reasons = table["end_reason"].reshape(shape)
    dominant = np.empty((len(speeds), len(radii)), dtype=object)
    for i in range(len(speeds)):
        for j in range(len(radii)):
            dominant[i, j] = Counter(reasons[:, j, i].tolist()).most_common(1)[0][0]
    profile = StabilityProfile(radii, speeds, completed.mean(axis=0).T, dominant, table)
    if png_path is not None:
        profile.plot(png_path, title)
    return profile
