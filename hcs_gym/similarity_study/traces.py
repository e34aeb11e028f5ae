"""Fig. 5: the commands of a recorded run beside a model's run on the same road, from the same start.

:func:`trace_commands` cuts the first seconds of a :class:`~hcs_gym.similarity_study.Run`'s applied
commands (steering delta in rad, P_f in N); :func:`plot_commands` draws a recorded run (left) and a
model's run (right) as the article's Fig. 5, with shared axes per row. ``hcs-gym demo`` and
``hcs-gym model-me`` draw their traces with it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hcs_gym.layout import DT_S
from hcs_gym.similarity_study.runs import Run


def trace_commands(run: Run, seconds: float) -> np.ndarray:
    """The (T, 2) commands (delta rad, P_f N) of the first ``seconds`` of ``run``: what Fig. 5 draws."""
    return run.commands[: round(seconds / DT_S)]


def plot_commands(recorded: Run, model: Run, seconds: float, path: Path, title: str | None = None) -> Path:
    """Fig. 5: steering and P_f over the first ``seconds`` of a recorded run (left) and of the model's
    run on the same road from the same start (right); shared axes per row. ``title`` defaults to
    "recorded vs model commands on the unseen road <road>". Returns ``path`` (a PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 5), sharex=True, sharey="row", layout="constrained")
    for column, (run, who) in enumerate(((recorded, recorded.driver), (model, model.source))):
        commands = trace_commands(run, seconds)
        t = np.arange(len(commands)) * DT_S
        axes[0, column].plot(t, commands[:, 0], lw=0.8, color="tab:blue")
        axes[1, column].plot(t, commands[:, 1] / 1000.0, lw=0.8, color="tab:red")
        axes[0, column].set_title(who)
        axes[1, column].set_xlabel("time (s)")
        for ax in axes[:, column]:
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("steering delta (rad)")
    axes[1, 0].set_ylabel("force P_f (kN)")
    fig.suptitle(title or f"recorded vs model commands on the unseen road {recorded.road}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
