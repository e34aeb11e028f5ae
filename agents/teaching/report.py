"""The report of a teaching session: p(t) with the advice-off stretches shaded, and each run's completion.

:func:`teaching_report` reads the recorded dataset (the per-step ``learning_p`` and ``advice_on``
infos and each episode's ``teaching`` record, :mod:`hcs_gym.recording.schema`), so a report can be
made again from any teaching recording. It writes ``p_t.png`` (matplotlib, Agg backend: the runs
one after another on one time axis, advice-off stretches shaded, the "learned" level dashed) and
``report.md`` (one row per run), and returns the report's text.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hcs_gym.recording import Episode, load
from hcs_gym.recording.schema import ADVICE_ON_INFO, LEARNING_P_INFO

PNG_NAME = "p_t.png"
TEXT_NAME = "report.md"


@dataclass(frozen=True)
class RunSummary:
    """One teaching run: how it ended, how far it got, how long the advice was off, its mean p."""

    index: int
    end_reason: str
    completion: float
    """Fraction of the road driven (arc length / road length)."""
    advice_off_s: float
    switches: int
    p_mean_on: float
    p_mean_off: float


def _teaching_episodes(path: Path) -> list[Episode]:
    episodes = [episode for episode in load(path) if episode.metadata.teaching is not None]
    if not episodes:
        raise ValueError(f"{path}: no teaching run recorded (no episode has a 'teaching' record)")
    return episodes


def _summary(episode: Episode) -> RunSummary:
    infos = episode.infos
    on = np.asarray(infos[ADVICE_ON_INFO][1:], dtype=bool)
    p = np.asarray(infos[LEARNING_P_INFO][1:], dtype=np.float64)

    def mean(mask: np.ndarray) -> float:
        values = p[mask & np.isfinite(p)]
        return float(values.mean()) if values.size else float("nan")

    arc = float(infos["arc_length_m"][-1])
    return RunSummary(
        episode.index,
        str(episode.metadata.end_reason),
        min(arc / float(infos["road_length_m"][-1]), 1.0),
        float((~on).sum() * episode.sample_period_s),
        len(episode.metadata.teaching["advice_switches"]),
        mean(on),
        mean(~on),
    )


def _plot(episodes: list[Episode], learned_p: float | None, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.2), dpi=100)
    offset = 0.0
    for episode in episodes:
        period = episode.sample_period_s
        time_s = offset + period * np.arange(episode.n_steps + 1)
        on = np.asarray(episode.infos[ADVICE_ON_INFO], dtype=bool)
        p = np.asarray(episode.infos[LEARNING_P_INFO], dtype=np.float64)
        off = np.flatnonzero(~on)
        if off.size:
            breaks = np.flatnonzero(np.diff(off) > 1)
            for start, stop in zip(np.r_[0, breaks + 1], np.r_[breaks, off.size - 1], strict=True):
                ax.axvspan(time_s[off[start]], time_s[off[stop]] + period, color="0.85", lw=0)
        ax.plot(time_s, p, color="tab:blue", lw=1.2)
        ax.axvline(offset, color="0.5", lw=0.6)
        offset = float(time_s[-1]) + period
    if learned_p is not None:
        ax.axhline(learned_p, color="tab:green", ls="--", lw=1, label=f"learned (p = {learned_p:.3f})")
        ax.legend(loc="lower right", fontsize=8)
    ax.set_xlabel("driving time over the runs (s); grey: advice off")
    ax.set_ylabel("p per symbol, eq. (39)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def teaching_report(dataset: Path, out: Path) -> str:
    """Write ``out/p_t.png`` and ``out/report.md`` for the teaching runs in ``dataset``; the text."""
    episodes = _teaching_episodes(Path(dataset))
    record = episodes[-1].metadata.teaching
    teacher_p = record.get("teacher_p")
    learned_p = None if teacher_p is None else float(record["learned_fraction"]) * float(teacher_p)
    png = _plot(episodes, learned_p, Path(out) / PNG_NAME)
    names = ", ".join(teacher["name"] for teacher in record["teachers"])
    lines = [
        f"# Teaching report: {dataset}",
        "",
        f"teachers {names} (blend {record['blend']}); p of eq. (39) over {record['window_symbols']} symbols "
        f"against {record['reference']}; learned at p >= {'-' if learned_p is None else f'{learned_p:.4f}'}",
        "",
        "| run | end | completion | advice off (s) | switches | mean p, advice on | mean p, advice off |",
        "|---|---|---|---|---|---|---|",
    ]
    for run in map(_summary, episodes):
        lines.append(
            f"| {run.index} | {run.end_reason} | {run.completion:.0%} | {run.advice_off_s:.1f} | "
            f"{run.switches} | {run.p_mean_on:.4f} | {run.p_mean_off:.4f} |"
        )
    lines += ["", f"p(t): {png}"]
    text = "\n".join(lines) + "\n"
    (Path(out) / TEXT_NAME).write_text(text)
    return text
