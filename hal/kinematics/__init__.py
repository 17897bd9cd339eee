"""Forward (and, in ``hal.ik``, inverse) kinematics over a :class:`formats.model.Skeleton`.

``reference`` is the plain-numpy implementation every faster kernel is
tested against.
"""
