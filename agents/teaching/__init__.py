"""Skill transfer: an HCS model (or any SB3-style policy) as a virtual teacher (``hcs-gym teach``).

* :mod:`~agents.teaching.teachers` - the one loader of a teacher argument (model files, ``preset:NAME``).
* :mod:`~agents.teaching.profile` - lambda_Gamma (eq. 39), the teacher's own p, the novelty summary.
* :mod:`~agents.teaching.advice` - the teachers' blended advice and the teacher's 2 s path.
* :mod:`~agents.teaching.coach` - the session companion: advice, novelty, p(t), HUD parts, recording.
* :mod:`~agents.teaching.tone` - the optional tone following the steering difference.
* :mod:`~agents.teaching.apprentice` - the headless apprentice (own law, RLS on the advice).
* :mod:`~agents.teaching.loop` - the headless teaching loop and advice schedule of experiments.
* :mod:`~agents.teaching.runs` - an in-memory run as a recorded episode.
* :mod:`~agents.teaching.report` - the session's report (p(t) PNG, completion per run).
"""
