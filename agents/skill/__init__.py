"""SPSA skill optimisation of a stable HCS model (the article's "Future Work").

* :mod:`~agents.skill.index` - skill indices J (energy per km + penalties by default), a registry.
* :mod:`~agents.skill.weights` - the model's weights as one vector theta, and a model with other ones.
* :mod:`~agents.skill.rollouts` - several models driven together (one vector env, or Ray tasks).
* :mod:`~agents.skill.gate` - the stability gate: >= 90 % of 20 unseen 2 km roads completed.
* :mod:`~agents.skill.optimise` - :func:`optimise_skill`: SPSA over theta with the mean-speed guard.
"""
