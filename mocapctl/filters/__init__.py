"""Stream filters as libraries: the maths behind ``trim``, ``resample``, ``smooth``,
``gapfill`` and ``normalise`` (``docs/filters.md``).

One module per filter, plain numpy (the Butterworth kernel in numba beside its
numpy reference). Each filter is a :class:`~mocapctl.filters.driver.Filter`:
it takes lists of frame dicts and gives back frame dicts, keeping only a
bounded number of frames, so ``mocapctl.filters.driver.run`` can push any
length of stream through it. Whole-take functions (``resample_motion`` …)
use the same code on arrays.
"""
