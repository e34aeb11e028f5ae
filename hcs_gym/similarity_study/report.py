"""Print and save a :class:`~hcs_gym.similarity_study.pipeline.StudyResult`.

Files under the output directory (``runs/similarity`` for ``hcs-gym similarity``):

* ``similarity_matrix.csv`` / ``.json`` / ``.png`` - the Table-3 matrix (CSV in the
  :class:`hcs_gym.evaluation.table.Table` format: two ``#`` header lines, then ``group`` and one
  column per group; ``pandas.read_csv(path, comment="#")`` reads it), its per-symbol log-likelihoods,
  and the heatmap;
* ``fidelity.csv`` - per driver the ceiling, own-model sigma and the closest other model;
* ``model_rollouts.csv`` - per model rollout its road, end reason, duration and speed (with models);
* ``classification.md`` - accuracy of every classifier (all drivers, and the matched pair alone),
  the confusion matrices, and one row per held-out run;
* ``classification_runs.csv`` - per held-out run and classifier: prediction, correct, margin;
* ``classification_sigma.csv`` - per held-out run its sigma to every reference;
* ``confusion.png`` - the confusion matrices side by side.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hcs_gym.evaluation.table import Table, markdown_table
from hcs_gym.similarity_study.classification import Classification
from hcs_gym.similarity_study.pipeline import StudyResult
from hcs_gym.similarity_study.table3 import save_matrix


def accuracy_table(result: StudyResult) -> Table:
    """One row per classifier (its key): runs, correct and accuracy over all drivers and over the matched
    pair, and the method in words."""
    pairs = result.pair_classifications or (None,) * len(result.classifications)
    rows = []
    for whole, pair in zip(result.classifications, pairs, strict=True):
        rows.append(
            {
                "classifier": whole.key,
                "runs": len(whole.runs),
                "correct": int(whole.correct.sum()),
                "accuracy": whole.accuracy,
                "pair_runs": 0 if pair is None else len(pair.runs),
                "pair_correct": 0 if pair is None else int(pair.correct.sum()),
                "pair_accuracy": float("nan") if pair is None else pair.accuracy,
                "method": whole.method,
            }
        )
    return Table.from_rows(rows)


def runs_table(result: StudyResult) -> Table:
    """One row per held-out run: run, road, driver, then per classifier its prediction, whether it is
    correct, and the margin (score of the true driver minus the best other)."""
    first = result.classifications[0]
    columns: dict[str, object] = {
        "run": [run.source for run in first.runs],
        "road": [run.road for run in first.runs],
        "driver": list(first.truth),
    }
    for c in result.classifications:
        columns |= {
            f"{c.key}_predicted": list(c.predicted),
            f"{c.key}_correct": c.correct,
            f"{c.key}_margin": c.margins,
        }
    return Table(columns)


def confusion_markdown(classification: Classification) -> str:
    """The confusion matrix as Markdown: rows true driver, columns predicted."""
    counts = classification.confusion()
    header = ["driver \\ predicted", *classification.classes]
    cells = [[name, *(str(n) for n in row)] for name, row in zip(classification.classes, counts, strict=True)]
    return markdown_table(header, cells)


def classification_markdown(result: StudyResult) -> str:
    """The classification report: accuracies, confusion matrices, per-run predictions."""
    if not result.classifications:
        return "Nothing was classified: " + "; ".join(result.notes or ("no held-out runs",)) + ".\n"
    pair = " vs ".join(result.pair or ())
    parts = [
        "# Driver classification",
        "",
        f"{len(result.classifications[0].runs)} held-out runs of {len(result.drivers)} drivers, each "
        f"assigned to the driver of highest score. `pair_*`: only {pair} (the matched pair) as "
        "candidates, over their runs.",
        "",
        accuracy_table(result).to_markdown(digits=3),
    ]
    for c in (*result.classifications, *result.pair_classifications):
        parts += ["", f"## {c.method}", "", confusion_markdown(c)]
    parts += ["", "## Per run", "", runs_table(result).to_markdown(digits=3), ""]
    return "\n".join(parts)


def format_study(result: StudyResult) -> str:
    """What ``hcs-gym similarity`` prints: the matrix, fidelity, accuracies and confusion matrices."""
    parts = [result.matrix.format(), "", result.fidelity.to_markdown(digits=3)]
    if result.rollouts is not None:
        parts += ["", result.rollouts.to_markdown(digits=4)]
    if result.classifications:
        parts += ["", accuracy_table(result).to_markdown(digits=3)]
        for c in (*result.classifications, *result.pair_classifications):
            parts += ["", c.method, confusion_markdown(c)]
    parts += [f"\n({note})" for note in result.notes]
    return "\n".join(parts)


def save_confusion_png(classifications: tuple[Classification, ...], path: str | Path) -> Path:
    """Confusion matrices side by side (counts written in the cells); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = len(classifications)
    k = max(len(c.classes) for c in classifications)
    fig, axes = plt.subplots(1, n, figsize=(n * (1.5 + 0.8 * k), 2.2 + 0.8 * k), dpi=100, squeeze=False)
    for ax, c in zip(axes[0], classifications, strict=True):
        counts = c.confusion()
        upper = max(1, int(counts.sum(axis=1).max()))
        ax.imshow(counts, cmap="Blues", vmin=0, vmax=upper)
        for (i, j), value in np.ndenumerate(counts):
            ax.text(
                j, i, str(value), ha="center", va="center", color="white" if value > upper / 2 else "black"
            )
        ax.set_xticks(range(len(c.classes)), c.classes, rotation=30, ha="right")
        ax.set_yticks(range(len(c.classes)), c.classes)
        ax.set_xlabel("predicted")
        ax.set_ylabel("driver")
        ax.set_title(f"{c.key}: {c.accuracy:.0%} correct", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def save_study(result: StudyResult, out_dir: str | Path) -> list[Path]:
    """Write every file of the module docstring under ``out_dir``; returns the paths."""
    out = Path(out_dir)
    paths = [*save_matrix(result.matrix, out), result.fidelity.to_csv(out / "fidelity.csv")]
    if result.rollouts is not None:
        paths.append(result.rollouts.to_csv(out / "model_rollouts.csv"))
    report = out / "classification.md"
    report.write_text(classification_markdown(result), encoding="utf-8")
    paths.append(report)
    if result.classifications:
        similarity = result.classifications[0]
        paths += [
            runs_table(result).to_csv(out / "classification_runs.csv"),
            similarity.runs_table().to_csv(out / "classification_sigma.csv"),
            save_confusion_png(result.classifications, out / "confusion.png"),
        ]
    return paths
