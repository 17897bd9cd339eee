"""Stream filters as libraries: the maths behind ``trim``, ``resample``, ``smooth``,
``gapfill``, ``normalise`` (``docs/filters.md``) and ``fk`` (``hal.kinematics``).

One module per filter, plain numpy (the Butterworth kernel in numba beside its
numpy reference). Each filter is a :class:`~mocapctl.filters.driver.Filter`:
it takes lists of frame dicts and gives back frame dicts, keeping only a
bounded number of frames, so ``mocapctl.filters.driver.run`` can push any
length of stream through it (``filter_file``: from any input ``formats.open``
reads). Whole-take functions (``resample_motion`` …)
use the same code on arrays.
"""
