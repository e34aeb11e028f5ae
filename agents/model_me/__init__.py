"""Model yourself: a person's runs -> their HCS model -> how alike it drives (``hcs-gym model-me``).

* :mod:`~agents.model_me.recording` - the runs, driven in the drive window and appended to one dataset;
* :mod:`~agents.model_me.split` - training, validation and ceiling runs, and how much more to drive;
* :mod:`~agents.model_me.training` - the driver's delay and deadband read off the runs, the HCS recipe;
* :mod:`~agents.model_me.scoring` - the model's rollouts, sigma beside the ceiling and the presets;
* :mod:`~agents.model_me.report` - the tables, Fig. 5 traces and the files written.
"""
