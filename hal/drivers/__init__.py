"""Built-in device drivers, one module a kind: ``files`` (every file ``formats.open`` reads:
``bvh:``, ``aoa:``, ``trc:``, ``c3d:``, ``asf:``), ``synth`` (``synth:``), ``net`` (``tcp://``,
``ws://``) and ``vmc`` (``vmc://``).

``hal.registry`` maps URI schemes to them; ``hal.query_drivers()`` lists every
driver, built-in or plugin, without opening a device.
"""
