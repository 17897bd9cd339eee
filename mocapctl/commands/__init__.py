"""Built-in subcommands: name -> "module:attribute" of a click command.

One thin module per command (parse options, call the libraries). Modules are
imported only when the command runs or help lists it, and import nothing heavy
at module level (numpy, numba, imageio and trimesh inside functions).
Third-party commands register in the entry-point group ``mocapctl.commands``.
"""

BUILTIN = {
    "batch": "mocapctl.commands.batch:batch",
    "capture": "mocapctl.commands.capture:capture",
    "convert": "mocapctl.commands.convert:convert",
    "devices": "mocapctl.commands.devices:devices",
    "fk": "mocapctl.commands.fk:fk",
    "gapfill": "mocapctl.commands.gapfill:gapfill",
    "info": "mocapctl.commands.info:info",
    "normalise": "mocapctl.commands.normalise:normalise",
    "render": "mocapctl.commands.render:render",
    "resample": "mocapctl.commands.resample:resample",
    "serve": "mocapctl.commands.serve:serve",
    "retarget": "mocapctl.commands.retarget:retarget",
    "smooth": "mocapctl.commands.smooth:smooth",
    "trim": "mocapctl.commands.trim:trim",
    "view": "mocapctl.commands.view:view",
}
