"""Built-in device drivers, one module each (``bvh``, ``aoa``, ``synth``, ``markers``, ``asf``).

``hal.registry`` maps URI schemes to them; ``hal.query_drivers()`` lists every
driver, built-in or plugin, without opening a device.
"""
