"""Input selection (the article's "Input Selection", eq. 36-38): the input representation
theta = [n_s n_c tau delay] (and the pedal output model) that maximises sigma(driver, model trained
with theta), searched by SPSA (:mod:`agents.spsa`) with the evaluations of an iteration run as Ray tasks.

* :mod:`~agents.selection.space` - the parameters of theta, their bounds (checked against the data
  before any training) and the start point;
* :mod:`~agents.selection.evaluation` - one evaluation of theta (train, roll out, sigma, completion)
  and the objectives;
* :mod:`~agents.selection.cache` - evaluations cached on disk (JSON lines), so a run resumes;
* :mod:`~agents.selection.search` - :func:`select_representation`.
"""

from agents.selection.evaluation import OBJECTIVES, EvaluationResult, SearchSettings
from agents.selection.search import Selection, select_representation
from agents.selection.space import DEFAULT_BOUNDS, representation_of, search_parameters, start_point

__all__ = [
    "DEFAULT_BOUNDS",
    "OBJECTIVES",
    "EvaluationResult",
    "SearchSettings",
    "Selection",
    "representation_of",
    "search_parameters",
    "select_representation",
    "start_point",
]
