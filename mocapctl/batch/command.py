"""The command a batch runs, as the runner needs it: its name, where it imports from, and the
argv of one job.

Which commands qualify, and what their options are, are read off the command's click
parameters by ``mocapctl/commands/batch.py`` (its ``file_command``): any
command whose parameters are an INPUT argument and an output -- a second argument
(``convert INPUT OUTPUT``) or an ``-o/--output`` option (``render``, ``fk``, the filters)
-- is file-to-file; nothing is listed by name, so a new command (``retarget``) or a
plugin's qualifies by its shape. The command's other options pass through to every job
unchanged. No module of ``mocapctl/batch/`` knows click: the command runs through the CLI
edge's ``mocapctl.messages.run``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from mocapctl.batch.errors import BatchUsageError

if TYPE_CHECKING:
    from mocapctl.batch.takes import Job


@dataclass(frozen=True)
class FileCommand:
    name: str
    spec: str                  # "module:attribute" of the click command, for the workers to import
    output_option: str | None  # "--output" (the option that names the output), None: OUTPUT is an argument
    has_force: bool = False    # whether it takes --force (given to every job under batch --force)
    #: the options that pass through to every job (not the output's, not --force), each
    #: spelling with the number of values it takes (0: a flag)
    options: dict = field(default_factory=dict, compare=False)

    def argv(self, job: Job, options: list[str], force: bool = False) -> list[str]:
        """The single command's argv for ``job``: what a user would type after ``mocapctl NAME``."""
        head = [job.input, job.output] if self.output_option is None else \
            [job.input, self.output_option, job.output]
        return head + list(options) + (["--force"] if force and self.has_force else [])

    def split(self, tokens: list[str]) -> tuple[list[str], list[str]]:
        """``tokens`` (what batch did not take for itself) as (inputs, the command's options).

        An option of the command takes its values with it (``--from-units cm``,
        ``--fps=30``); every other word is an input; after ``--`` all are inputs.
        """
        inputs, options = [], []
        it = iter(tokens)
        for tok in it:
            if tok == "--":
                inputs.extend(it)
                break
            if tok.startswith("-") and tok != "-":
                name, eq, _ = tok.partition("=")
                if name not in self.options:
                    raise BatchUsageError(f"{self.name} has no option {name!r} "
                                          f"(mocapctl {self.name} --help lists them)")
                options.append(tok)
                if not eq:
                    for _ in range(self.options[name]):
                        value = next(it, None)
                        if value is None:
                            raise BatchUsageError(f"option {name!r} of {self.name} needs a value")
                        options.append(value)
            else:
                inputs.append(tok)
        return inputs, options
