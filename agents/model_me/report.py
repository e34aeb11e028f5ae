"""The "model yourself" report: how your model drives, how alike it is, and Fig. 5 traces.

* :func:`driving_table` - runs, completed runs and mean speed (v_eta, m/s) of you and of your model on
  your roads, and of your model on unseen roads;
* :func:`similarity_rows` - sigma(you, X) for X = your held-out runs (the ceiling), your model and
  each preset, with its ratio to your ceiling and, for a preset, the preset's own ceiling;
* :func:`save_report` - both tables as CSV, ``report.md`` (tables, split and notes), the sigma matrix
  (CSV, JSON, PNG) and ``<name>_commands.png`` (:func:`hcs_gym.similarity_study.traces.plot_commands`:
  your commands on your first held-out road against your model's on the same road).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agents.model_me.scoring import ModelRollouts
from hcs_gym.evaluation import Table
from hcs_gym.similarity import SimilarityMatrix
from hcs_gym.similarity_study import Run, held_out_label, model_label
from hcs_gym.similarity_study.table3 import save_matrix
from hcs_gym.similarity_study.traces import plot_commands

TRACE_S = 60.0
"""Length of the Fig. 5 traces, s."""


def _driving_row(who: str, roads: str, runs: Sequence[Run]) -> dict[str, object]:
    driven = [run for run in runs if run.n_steps]
    return {
        "who": who,
        "roads": roads,
        "runs": len(runs),
        "completed": sum(run.completed for run in runs),
        "mean_speed_mps": float(np.mean([run.states[:, 1].mean() for run in driven]))
        if driven
        else float("nan"),
    }


def driving_table(name: str, rollouts: ModelRollouts) -> Table:
    """Completion and mean speed of you and your model on your roads, and of your model on unseen roads."""
    rows = [
        _driving_row(name, "yours", rollouts.person),
        _driving_row(model_label(name), "yours", rollouts.driven),
    ]
    if rollouts.unseen:
        rows.append(_driving_row(model_label(name), "unseen", rollouts.unseen))
    return Table.from_rows(rows)


def _sigma(matrix: SimilarityMatrix, row: str, column: str) -> float:
    labels = list(matrix.labels)
    return float(np.asarray(matrix.sigma)[labels.index(row), labels.index(column)])


def similarity_rows(name: str, matrix: SimilarityMatrix, presets: Sequence[str]) -> Table:
    """sigma(your references, X) for your held-out runs, your model and each preset's training runs,
    its ratio to your ceiling, and each preset's own ceiling (sigma(preset, preset held-out))."""
    ceiling = _sigma(matrix, name, held_out_label(name))
    compared = [("your held-out runs (ceiling)", held_out_label(name), float("nan"))]
    compared.append((model_label(name), model_label(name), float("nan")))
    compared += [(p, p, _sigma(matrix, p, held_out_label(p))) for p in presets]
    rows = []
    for what, label, own_ceiling in compared:
        sigma = _sigma(matrix, name, label)
        rows.append(
            {
                "you against": what,
                "sigma": sigma,
                "of_your_ceiling": sigma / ceiling if ceiling > 0.0 else float("nan"),
                "their_ceiling": own_ceiling,
            }
        )
    return Table.from_rows(rows)


@dataclass
class PersonalReport:
    """Everything the report shows (module docstring)."""

    name: str
    driving: Table
    similarity: Table
    matrix: SimilarityMatrix
    rollouts: ModelRollouts
    held_out_runs: list[Run]
    split_text: str
    notes: list[str] = field(default_factory=list)

    def markdown(self) -> str:
        """The report as Markdown: the split, the two tables, the notes."""
        return "\n".join(
            [
                f"# {self.name}'s HCS model",
                "",
                "```",
                self.split_text,
                "```",
                "",
                "## Driving",
                "",
                self.driving.to_markdown(digits=3),
                "",
                "## Similarity (sigma, eq. 14)",
                "",
                self.similarity.to_markdown(digits=3),
                "",
                "## Notes",
                "",
                *(f"* {note}" for note in self.notes),
                "",
            ]
        )


def save_report(report: PersonalReport, out: Path) -> list[Path]:
    """Write the report's files under ``out`` (module docstring); returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [
        report.driving.to_csv(out / "driving.csv"),
        report.similarity.to_csv(out / "similarity.csv"),
    ]
    (out / "report.md").write_text(report.markdown(), encoding="utf-8")
    paths.append(out / "report.md")
    paths += save_matrix(report.matrix, out, stem="similarity_matrix")
    recorded, model = report.held_out_runs[0], report.rollouts.held_out[0]
    title = f"{report.name} vs {model_label(report.name)} on {recorded.road} (held out from training)"
    paths.append(plot_commands(recorded, model, TRACE_S, out / f"{report.name}_commands.png", title))
    return paths
