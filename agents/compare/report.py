"""The comparison's table, the thesis check, and its pictures.

:func:`comparison_table` has one row per policy and seed: ``policy``, ``kind``, ``driver``, ``seed``;
``completion_rate`` and the criteria means of :func:`agents.compare.scoring.summary_criteria`;
``sigma_<driver>`` for every human reference; ``stability_completed`` (share of s-curve cells
completed); ``train_wall_s``, ``samples``, ``experience_s``; ``origin``.

The article's thesis: *the HCS models' sigma to their own human is higher than every RL
and BC baseline's*. :func:`thesis_verdicts` checks it per driver against every BC model (of any
driver) and every RL policy, with seeds: it **holds for every seed** when the lowest sigma of the
driver's HCS models is above the highest of any baseline, **holds on the seed means** when only the
mean of the HCS models beats every baseline policy's mean over its seeds, and otherwise **does not
hold**. Baselines with no scorable rollout (they left the road at once) count as not similar. Another
driver's BC model is a baseline too (the thesis says every BC baseline): for the matched pair tom/tim
the other one's BC model can be the closest.

Files (:func:`save_report`): ``compare.md`` (the command, the table, its means over seeds
(:func:`seed_means`), the verdict lines), ``compare.csv``, ``compare_means.csv`` and ``verdict.csv``
(:class:`hcs_gym.evaluation.Table` CSV), ``sigma.png`` (bar chart: sigma to each human of its
scripted driver, its HCS and BC models, the RL policies, beside the ceiling), ``completion.png`` and
``stability.png`` (the stability maps side by side, first seed).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.compare.scoring import SimilarityScores, file_stem, summary_criteria
from agents.compare.training import KIND_NAMES, Entry
from hcs_gym.evaluation import EvaluationTable, StabilityProfile, Table

BASELINE_KINDS = ("bc", "ppo", "sac", "td3")
"""Kinds the thesis compares the HCS models with."""
SUMMARY_COLUMNS = (
    "completion_rate",
    "average_speed_mps",
    "rms_offset_m",
    "energy_kJ_per_km",
    "max_abs_lat_accel_mps2",
    "rms_steer_rate_radps",
    "rms_force_rate_Nps",
)
COST_COLUMNS = ("stability_completed", "train_wall_s", "samples", "experience_s")


def sigma_column(driver: str) -> str:
    return f"sigma_{driver}"


def comparison_table(
    entries: Sequence[Entry],
    criteria: Mapping[str, EvaluationTable],
    similarity: SimilarityScores,
    profiles: Mapping[str, StabilityProfile],
) -> Table:
    """One row per policy and seed (module docstring)."""
    rows = []
    for entry in entries:
        rows.append(
            {
                "policy": entry.name,
                "kind": entry.kind,
                "driver": entry.driver,
                "seed": entry.seed,
                **summary_criteria(criteria[entry.label]),
                **{sigma_column(d): s for d, s in similarity.sigma[entry.label].items()},
                "stability_completed": float(np.mean(profiles[entry.label].success_rate)),
                "train_wall_s": entry.train_wall_s,
                "samples": entry.samples,
                "experience_s": entry.experience_s,
                "origin": entry.origin,
            }
        )
    return Table.from_rows(rows)


@dataclass(frozen=True)
class Verdict:
    """The thesis for one driver (module docstring): its HCS models' sigma per seed, the baseline
    policy and seed with the highest sigma (``best_baseline``, ``best_baseline_seed``,
    ``best_baseline_sigma``: what "every seed" is checked against) and the baseline policy with the
    highest mean over its seeds (``closest_baseline``, ``closest_baseline_mean``: what the seed means
    are checked against); "" and NaN when no baseline is scorable."""

    driver: str
    ceiling_sigma: float
    hcs_seeds: tuple[int, ...]
    hcs_sigmas: tuple[float, ...]
    best_baseline: str
    best_baseline_seed: int
    best_baseline_sigma: float
    closest_baseline: str
    closest_baseline_mean: float
    outcome: str

    @property
    def hcs_mean(self) -> float:
        return float(np.mean(self.hcs_sigmas)) if self.hcs_sigmas else math.nan

    def line(self) -> str:
        """One line: the HCS models' sigma per seed, the strongest baselines, the ceiling, the outcome."""
        seeds = ", ".join(f"seed {k} {s:.3f}" for k, s in zip(self.hcs_seeds, self.hcs_sigmas, strict=True))
        if self.best_baseline:
            baselines = (
                f"highest baseline: {self.best_baseline} seed {self.best_baseline_seed} "
                f"{self.best_baseline_sigma:.3f}; highest baseline seed mean: {self.closest_baseline} "
                f"{self.closest_baseline_mean:.3f}"
            )
        else:
            baselines = "no baseline scorable"
        return (
            f"{self.driver}: HCS {self.driver} sigma {self.hcs_mean:.3f} ({seeds or 'none scorable'}); "
            f"{baselines}; ceiling {self.ceiling_sigma:.3f} -> thesis {self.outcome}"
        )


def thesis_verdicts(table: Table, drivers: Sequence[str], ceiling: Mapping[str, float]) -> list[Verdict]:
    """Per driver with HCS models in ``table``: does its HCS models' sigma beat every baseline's?"""
    kinds, policies, owners, seeds = table["kind"], table["policy"], table["driver"], table["seed"]
    baseline = np.isin(kinds, BASELINE_KINDS)
    verdicts = []
    for driver in drivers:
        sigma = table[sigma_column(driver)]
        own = (kinds == "hcs") & (owners == driver)
        if not own.any():
            continue
        scored_own = own & np.isfinite(sigma)
        hcs = tuple(float(s) for s in sigma[scored_own])
        hcs_seeds = tuple(int(k) for k in seeds[scored_own])
        scored = baseline & np.isfinite(sigma)
        if scored.any():
            best_row = int(np.flatnonzero(scored)[np.argmax(sigma[scored])])
            best_name, best_seed, best = str(policies[best_row]), int(seeds[best_row]), float(sigma[best_row])
            means = {p: float(np.mean(sigma[scored & (policies == p)])) for p in np.unique(policies[scored])}
            closest = max(means, key=means.__getitem__)
            closest_mean = means[closest]
        else:
            best_name, best_seed, best, closest, closest_mean = "", -1, -math.inf, "", -math.inf
        if not hcs:
            outcome = "does not hold (no scorable rollout of its HCS models)"
        elif min(hcs) > best:
            outcome = "holds for every seed"
        elif float(np.mean(hcs)) > closest_mean:
            outcome = f"holds on the seed means only ({best_name} seed {best_seed} is above an HCS seed)"
        else:
            hcs_mean = float(np.mean(hcs))
            outcome = f"does not hold ({closest}'s seed mean {closest_mean:.3f} >= HCS {hcs_mean:.3f})"
        verdicts.append(
            Verdict(
                driver,
                float(ceiling.get(driver, math.nan)),
                hcs_seeds,
                hcs,
                best_name,
                best_seed,
                best if math.isfinite(best) else math.nan,
                closest,
                closest_mean if math.isfinite(closest_mean) else math.nan,
                outcome,
            )
        )
    return verdicts


_VERDICT_COLUMNS = (
    "driver",
    "ceiling_sigma",
    "hcs_sigma_mean",
    "hcs_sigma_min",
    "hcs_sigma_max",
    "best_baseline",
    "best_baseline_seed",
    "best_baseline_sigma",
    "closest_baseline",
    "closest_baseline_seed_mean",
    "thesis",
)


def verdict_table(verdicts: Sequence[Verdict]) -> Table:
    """The verdicts as a table (one row per driver)."""
    return Table.from_rows(
        [
            {
                "driver": v.driver,
                "ceiling_sigma": v.ceiling_sigma,
                "hcs_sigma_mean": v.hcs_mean,
                "hcs_sigma_min": min(v.hcs_sigmas) if v.hcs_sigmas else math.nan,
                "hcs_sigma_max": max(v.hcs_sigmas) if v.hcs_sigmas else math.nan,
                "best_baseline": v.best_baseline,
                "best_baseline_seed": v.best_baseline_seed,
                "best_baseline_sigma": v.best_baseline_sigma,
                "closest_baseline": v.closest_baseline,
                "closest_baseline_seed_mean": v.closest_baseline_mean,
                "thesis": v.outcome,
            }
            for v in verdicts
        ],
        list(_VERDICT_COLUMNS),
    )


def seed_means(table: Table) -> Table:
    """One row per policy: ``policy``, ``kind``, ``driver``, ``seeds`` (how many), then the mean over
    its seeds of every numeric column (NaN entries ignored; NaN when all are)."""
    numeric = [n for n in table.names if n not in ("policy", "kind", "driver", "seed", "origin")]
    rows = []
    for name in dict.fromkeys(table["policy"].tolist()):
        mine = table["policy"] == name
        row = {"policy": name, "kind": table["kind"][mine][0], "driver": table["driver"][mine][0]}
        row["seeds"] = int(mine.sum())
        for column in numeric:
            values = table[column][mine].astype(np.float64)
            finite = values[np.isfinite(values)]
            row[column] = float(finite.mean()) if finite.size else math.nan
        rows.append(row)
    return Table.from_rows(rows, ["policy", "kind", "driver", "seeds", *numeric])


def display_columns(table: Table) -> list[str]:
    """The columns shown in Markdown and printed: all but ``origin``."""
    return [name for name in table.names if name != "origin"]


def markdown_report(
    table: Table, verdicts: Sequence[Verdict], command: str, notes: Sequence[str] = ()
) -> str:
    """``compare.md``: the command, the table, the thesis lines and table."""
    lines = [
        "# hcs-gym compare",
        "",
        f"`{command}`",
        "",
        *notes,
        "",
        table.to_markdown(display_columns(table), digits=3),
        "",
        "## Means over seeds",
        "",
        seed_means(table).to_markdown(digits=3),
        "",
        "## Thesis: the HCS models' sigma to their own human is higher than every RL and BC baseline's",
        "",
        *(f"- {v.line()}" for v in verdicts),
        "",
        verdict_table(verdicts).to_markdown(digits=3) if verdicts else "(no HCS models)",
        "",
    ]
    return "\n".join(lines)


# -- plots -----------------------------------------------------------------------------------------------
def _pyplot() -> Any:
    """matplotlib.pyplot, imported late and headless."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _spread(values: np.ndarray) -> tuple[float, float, float]:
    """(mean, mean - min, max - mean) of the finite values; NaNs when there are none."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return math.nan, 0.0, 0.0
    mean = float(finite.mean())
    return mean, mean - float(finite.min()), float(finite.max()) - mean


def plot_sigma(table: Table, drivers: Sequence[str], ceiling: Mapping[str, float], path: Path) -> Path:
    """Grouped bars per human: the ceiling, its scripted driver, its HCS and BC models, each RL
    algorithm (means over seeds, whiskers min-max)."""
    plt = _pyplot()
    kinds = table["kind"]
    rl_kinds = [k for k in dict.fromkeys(kinds.tolist()) if k not in ("scripted", "hcs", "bc")]
    series = ["ceiling", "scripted", "hcs", "bc", *rl_kinds]
    colours = dict(zip(series, plt.get_cmap("tab10").colors, strict=False))
    width = 0.8 / len(series)
    figure, axis = plt.subplots(figsize=(1.6 + 1.5 * len(drivers), 4.0), layout="constrained")
    for j, name in enumerate(series):
        heights, low, high = [], [], []
        for driver in drivers:
            if name == "ceiling":
                mean, below, above = float(ceiling.get(driver, math.nan)), 0.0, 0.0
            else:
                rows = (kinds == name) & ((table["driver"] == driver) | (name in rl_kinds))
                mean, below, above = _spread(table[sigma_column(driver)][rows])
            heights.append(mean)
            low.append(below)
            high.append(above)
        x = np.arange(len(drivers)) + (j - (len(series) - 1) / 2) * width
        label = "ceiling (recorded vs held-out)" if name == "ceiling" else KIND_NAMES[name]
        axis.bar(
            x, np.nan_to_num(heights), width, yerr=[low, high], capsize=2, label=label, color=colours[name]
        )
    axis.set_xticks(np.arange(len(drivers)), drivers)
    axis.set_xlabel("human reference (recordings of the preset)")
    axis.set_ylabel("sigma (eq. 14) to that human")
    axis.set_title("similarity to each human: own scripted driver, own HCS / BC model, RL")
    axis.legend(fontsize=8, ncols=2)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def plot_completion(table: Table, path: Path) -> Path:
    """Horizontal bars: completion rate of each policy (mean over seeds, one dot per seed)."""
    plt = _pyplot()
    names = list(dict.fromkeys(table["policy"].tolist()))
    rates = table["completion_rate"]
    figure, axis = plt.subplots(figsize=(6.5, 0.9 + 0.3 * len(names)), layout="constrained")
    for i, name in enumerate(names):
        values = rates[table["policy"] == name]
        axis.barh(i, float(np.mean(values)) * 100, color="tab:blue", alpha=0.7)
        axis.plot(values * 100, np.full(values.shape, i), "k.", ms=4)
    axis.set_yticks(range(len(names)), names)
    axis.invert_yaxis()
    axis.set_xlim(0, 100)
    axis.set_xlabel("unseen roads completed, % (bar: seed mean, dots: seeds)")
    axis.set_title("completion")
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def plot_stability_tiles(entries: Sequence[Entry], png_dir: Path, path: Path) -> Path | None:
    """The stability maps of the first seed of every policy side by side (tiles of their own PNGs):
    one row per driver (scripted, HCS, BC), then one row of RL policies."""
    plt = _pyplot()
    first: dict[str, Entry] = {}
    for entry in entries:
        first.setdefault(entry.name, entry)
    rows: dict[str, list[Entry]] = {}
    for entry in first.values():
        rows.setdefault(entry.driver or "RL", []).append(entry)
    files = {e.label: png_dir / f"{file_stem(e.label)}.png" for e in first.values()}
    if not files or not all(f.exists() for f in files.values()):
        return None
    n_rows, n_cols = len(rows), max(len(r) for r in rows.values())
    height, width = plt.imread(next(iter(files.values()))).shape[:2]
    scale = 3.2 / width
    figure, axes = plt.subplots(
        n_rows, n_cols, figsize=(n_cols * width * scale, n_rows * height * scale), squeeze=False
    )
    for axis in axes.flat:
        axis.axis("off")
    for i, row in enumerate(rows.values()):
        for j, entry in enumerate(row):
            axes[i, j].imshow(plt.imread(files[entry.label]))
    figure.subplots_adjust(0, 0, 1, 1, 0.02, 0.02)
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


def save_report(
    out: Path,
    table: Table,
    verdicts: Sequence[Verdict],
    drivers: Sequence[str],
    ceiling: Mapping[str, float],
    entries: Sequence[Entry],
    stability_dir: Path,
    command: str,
    notes: Sequence[str] = (),
) -> list[Path]:
    """Write every file of the module docstring under ``out``; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    markdown = out / "compare.md"
    markdown.write_text(markdown_report(table, verdicts, command, notes), encoding="utf-8")
    files = [markdown, table.to_csv(out / "compare.csv"), seed_means(table).to_csv(out / "compare_means.csv")]
    if verdicts:
        files.append(verdict_table(verdicts).to_csv(out / "verdict.csv"))
    files += [
        plot_sigma(table, drivers, ceiling, out / "sigma.png"),
        plot_completion(table, out / "completion.png"),
    ]
    tiles = plot_stability_tiles(entries, stability_dir, out / "stability.png")
    if tiles is not None:
        files.append(tiles)
    return files
