"""Which commands a batch can run, and the argv of one take.

Any click command whose parameters are an INPUT argument and an output --
a second argument (``convert INPUT OUTPUT``) or an ``-o/--output`` option
(``render``, ``fk``, the filters) -- is file-to-file; nothing is listed by
name, so a new command (``retarget``) or a plugin's qualifies by its shape.
The command's other options pass through to every take unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import click

from mocapctl.batch.errors import BatchUsageError
from mocapctl.batch.takes import Take


@dataclass(frozen=True)
class FileCommand:
    name: str
    spec: str                 # "module:attribute" of the click command, for the workers to import
    command: click.Command
    output_option: str | None  # "--output" (the option that names the output), None: OUTPUT is an argument

    @property
    def has_force(self) -> bool:
        return any(p.name == "force" for p in self.command.params)

    def argv(self, take: Take, options: list[str], force: bool = False) -> list[str]:
        """The single command's argv for ``take``: what a user would type after ``mocapctl NAME``."""
        head = [take.input, take.output] if self.output_option is None else \
            [take.input, self.output_option, take.output]
        return head + list(options) + (["--force"] if force and self.has_force else [])

    def split(self, tokens: list[str]) -> tuple[list[str], list[str]]:
        """``tokens`` (what batch did not take for itself) as (inputs, the command's options).

        An option of the command takes its values with it (``--from-units cm``,
        ``--fps=30``); every other word is an input; after ``--`` all are inputs.
        """
        table = {}
        for p in self.command.params:
            if isinstance(p, click.Option) and not self._is_io(p):
                for o in p.opts + p.secondary_opts:
                    table[o] = 0 if (p.is_flag or p.count) else p.nargs
        inputs, options = [], []
        it = iter(tokens)
        for tok in it:
            if tok == "--":
                inputs.extend(it)
                break
            if tok.startswith("-") and tok != "-":
                name, eq, _ = tok.partition("=")
                if name not in table:
                    raise BatchUsageError(f"{self.name} has no option {name!r} "
                                          f"(mocapctl {self.name} --help lists them)")
                options.append(tok)
                if not eq:
                    for _ in range(table[name]):
                        value = next(it, None)
                        if value is None:
                            raise BatchUsageError(f"option {name!r} of {self.name} needs a value")
                        options.append(value)
            else:
                inputs.append(tok)
        return inputs, options

    def _is_io(self, p: click.Parameter) -> bool:
        return p.name == "force" or (self.output_option is not None and self.output_option in p.opts)

    def check(self, take: Take, options: list[str]) -> None:
        """Parse one take's argv as the command would (types, choices, files that must
        exist), so that bad usage is one exit 2 before any take runs."""
        try:
            ctx = self.command.make_context(f"mocapctl {self.name}", self.argv(take, options))
            ctx.close()
        except click.UsageError as e:
            raise BatchUsageError(f"{self.name}: {e.format_message()}") from None


def file_command(name: str, command: click.Command, spec: str) -> FileCommand:
    """``command`` as a FileCommand; BatchUsageError if it is not file-to-file."""
    args = [p for p in command.params if isinstance(p, click.Argument)]
    if isinstance(command, click.Group) or not args or len(args) > 2 or any(a.nargs != 1 for a in args):
        raise BatchUsageError(f"{name!r} is not a file-to-file command (one INPUT and an output)")
    if len(args) == 2:
        return FileCommand(name, spec, command, None)
    for p in command.params:
        if isinstance(p, click.Option) and p.name == "output" and not p.is_flag:
            longs = [o for o in p.opts if o.startswith("--")]
            return FileCommand(name, spec, command, (longs or p.opts)[0])
    raise BatchUsageError(f"{name!r} writes no output file (it has no OUTPUT or -o), "
                          "so it cannot run in a batch")
