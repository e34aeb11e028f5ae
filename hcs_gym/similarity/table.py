"""A Table-3-style similarity matrix between named groups: text table, JSON and heatmap PNG."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass(frozen=True)
class SimilarityMatrix:
    """sigma between every pair of named groups (article Table 3).

    Attributes:
        labels: group names, in row/column order.
        sigma: (n, n) similarity, symmetric, 1 on the diagonal, never clipped.
        per_symbol_log_likelihood: (n, n) ``log P(O_i | lambda-hat_j) / T_i`` (natural log).
        reference_groups: names whose trajectories fitted the scaling and codebook (empty: a fitted
            reference was reused).
    """

    labels: Sequence[str]
    sigma: np.ndarray
    per_symbol_log_likelihood: np.ndarray
    reference_groups: Sequence[str] = field(default=())

    def format(self, digits: int = 3) -> str:
        """The matrix as a plain-text table, rows and columns labelled, like the article's Table 3."""
        labels = list(self.labels)
        width = max(8, *(len(label) for label in labels))
        cell = max(digits + 3, 7)
        lines = ["sigma".ljust(width) + "".join(label.rjust(max(cell, len(label)) + 2) for label in labels)]
        for label, row in zip(labels, self.sigma, strict=True):
            values = "".join(
                f"{value:.{digits}f}".rjust(max(cell, len(other)) + 2)
                for value, other in zip(row, labels, strict=True)
            )
            lines.append(label.ljust(width) + values)
        if self.reference_groups:
            lines.append(f"(codebook and scaling fitted on: {', '.join(self.reference_groups)})")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-compatible contents."""
        return {
            "labels": list(self.labels),
            "sigma": self.sigma.tolist(),
            "per_symbol_log_likelihood": self.per_symbol_log_likelihood.tolist(),
            "reference_groups": list(self.reference_groups),
        }

    def save_json(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as JSON; returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=2))
        return path

    def save_png(self, path: str | Path, title: str | None = None) -> Path:
        """Heatmap of sigma with every value written in its cell; returns the path."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        n = len(self.labels)
        fig, ax = plt.subplots(figsize=(1.6 + 1.3 * n, 1.2 + 1.1 * n), dpi=100)
        upper = max(1.0, float(np.max(self.sigma)))
        image = ax.imshow(self.sigma, cmap="viridis", vmin=0.0, vmax=upper)
        for i in range(n):
            for j in range(n):
                value = self.sigma[i, j]
                ax.text(
                    j,
                    i,
                    f"{value:.3f}",
                    ha="center",
                    va="center",
                    color="black" if value > 0.6 * upper else "white",
                    fontsize=9,
                )
        ax.set_xticks(range(n), self.labels, rotation=30, ha="right")
        ax.set_yticks(range(n), self.labels)
        ax.set_title(title or "similarity sigma (eq. 14)")
        fig.colorbar(image, ax=ax, fraction=0.046, pad=0.04)
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
        return path
