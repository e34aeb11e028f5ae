"""``hcs-gym compare``: scripted drivers, their HCS and BC models, and RL baselines on the same unseen roads.

* :mod:`~agents.compare.budget` - :class:`Budget`, :data:`BUDGETS` ("tiny", "full");
* :mod:`~agents.compare.recipes` - how a preset's imitation models are made (demonstrations,
  representation);
* :mod:`~agents.compare.training` - :class:`Entry` (one policy and seed with its training cost);
  training, caching and loading the models;
* :mod:`~agents.compare.scoring` - skill criteria, stability maps, sigma to every human;
* :mod:`~agents.compare.report` - the table, the thesis verdicts, Markdown, CSV and PNG files;
* :mod:`~agents.compare.run` - :func:`compare` -> :class:`ComparisonResult`.
"""

from agents.compare.budget import BUDGETS, Budget, budget_named
from agents.compare.report import Verdict, comparison_table, thesis_verdicts
from agents.compare.run import ComparisonResult, compare
from agents.compare.training import Entry

__all__ = [
    "BUDGETS",
    "Budget",
    "ComparisonResult",
    "Entry",
    "Verdict",
    "budget_named",
    "compare",
    "comparison_table",
    "thesis_verdicts",
]
