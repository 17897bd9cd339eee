"""Built-in subcommands: name -> "module:attribute" of a click command.

One thin module per command (parse options, call the libraries). Modules are
imported only when the command runs or help lists it, and import nothing heavy
at module level (numpy, numba, imageio and trimesh inside functions).
Third-party commands register in the entry-point group ``mocapctl.commands``.
"""

BUILTIN = {
    "gapfill": "mocapctl.commands.gapfill:gapfill",
    "normalise": "mocapctl.commands.normalise:normalise",
    "resample": "mocapctl.commands.resample:resample",
    "smooth": "mocapctl.commands.smooth:smooth",
    "trim": "mocapctl.commands.trim:trim",
}
