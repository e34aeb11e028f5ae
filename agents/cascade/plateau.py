"""The stopping rules of the training phases: stop after ``patience`` epochs without a significant
change of the score, or at a hard epoch limit."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal


@dataclass
class Plateau:
    """Track a score to be minimised, one value per epoch.

    ``rule="improvement"`` (NDEKF phases): an epoch is significant when it lowers the best score
    so far by more than ``min_relative_change`` times that best score.

    ``rule="change"`` (cascor 1.2's rule for quickprop): an epoch is significant when the score
    differs from the last significant one by more than ``min_relative_change`` of it, in either
    direction; the first epoch only sets the reference. With ``wait_for_change`` (cascor's
    candidate phase) patience starts counting only after the first significant change: "keep
    going until the score has changed by a significant amount, and then until it does not change
    significantly for Patience epochs".

    The phase is over after ``patience`` epochs without a significant one, or at ``max_epochs``.
    """

    patience: int
    min_relative_change: float
    max_epochs: int
    rule: Literal["improvement", "change"] = "improvement"
    wait_for_change: bool = False
    best: float = field(default=float("inf"), init=False)
    epochs: int = field(default=0, init=False)
    _reference: float | None = field(default=None, init=False)
    _since_significant: int = field(default=0, init=False)
    _counting: bool = field(default=True, init=False)

    def __post_init__(self) -> None:
        if self.patience < 1:
            raise ValueError(f"patience must be >= 1 epoch, got {self.patience}")
        if self.max_epochs < 1:
            raise ValueError(f"max_epochs must be >= 1, got {self.max_epochs}")
        if self.min_relative_change < 0.0:
            raise ValueError(f"min_relative_change must be >= 0, got {self.min_relative_change}")
        if self.rule not in ("improvement", "change"):
            raise ValueError(f"rule must be 'improvement' or 'change', got {self.rule!r}")
        self._counting = not self.wait_for_change

    def start_from(self, score: float) -> None:
        """Set the starting score (before any epoch) as the first reference."""
        self._reference = self.best = score

    def update(self, score: float) -> bool:
        """Record one epoch's score; return True if it is the lowest so far."""
        self.epochs += 1
        if self._reference is None:
            self._reference = score
        else:
            if self.rule == "improvement":
                significant = score < self.best - self.min_relative_change * abs(self.best)
            else:
                significant = abs(score - self._reference) > self.min_relative_change * abs(self._reference)
            if significant:
                self._reference = score
                self._counting = True
                self._since_significant = 0
            else:
                self._since_significant += 1
        is_best = score < self.best
        if is_best:
            self.best = score
        return is_best

    @property
    def done(self) -> bool:
        """True once the phase should stop."""
        return self.epochs >= self.max_epochs or (self._counting and self._since_significant >= self.patience)
