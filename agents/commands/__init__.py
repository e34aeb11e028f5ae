"""Sub-commands of ``hcs-gym``, one module each (see :mod:`agents.cli`)."""
