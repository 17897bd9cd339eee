"""Built-in device drivers, one module each: ``bvh``, ``aoa``, ``synth``.

This package is also ``hal.drivers()``: calling it lists every driver
(:func:`hal.registry.drivers`). A package and a function cannot share the
name ``hal.drivers`` otherwise (importing a driver sets the attribute to this
package), so the package module is made callable.
"""

import sys
import types


class _CallableModule(types.ModuleType):
    def __call__(self):
        """Every driver with its description and static capabilities; opens no device."""
        from hal.registry import drivers

        return drivers()


sys.modules[__name__].__class__ = _CallableModule
