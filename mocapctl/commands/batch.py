"""``mocapctl batch COMMAND INPUTS... -o TEMPLATE``: one file-to-file command over many takes.

What batch needs to know of the command it runs is read here, off its click parameters
(:func:`file_command`, :func:`check`): the library (``mocapctl/batch/``) knows no click.
"""

from __future__ import annotations

import sys

import click

from mocapctl.options import force_opt

_FIELDS = "{stem} {name} {ext} {parent} {relpath} {reldir}"


def _spec(command: click.Command) -> str:
    """"module:attribute" under which ``command`` imports, for the worker processes."""
    module = sys.modules.get(getattr(command.callback, "__module__", ""), None)
    for attr, value in vars(module or object()).items():
        if value is command:
            return f"{module.__name__}:{attr}"
    from mocapctl.batch.errors import BatchUsageError

    raise BatchUsageError(f"{command.name!r} cannot be imported by name, so it cannot run in workers")


def file_command(name: str, command: click.Command, spec: str):
    """``command`` as a :class:`mocapctl.batch.command.FileCommand`; BatchUsageError if it is not
    file-to-file (one INPUT argument, and an OUTPUT argument or an ``-o/--output`` option)."""
    from mocapctl.batch.command import FileCommand
    from mocapctl.batch.errors import BatchUsageError

    args = [p for p in command.params if isinstance(p, click.Argument)]
    if isinstance(command, click.Group) or not args or len(args) > 2 or any(a.nargs != 1 for a in args):
        raise BatchUsageError(f"{name!r} is not a file-to-file command (one INPUT and an output)")
    output_option = None
    if len(args) == 1:
        output = next((p for p in command.params if isinstance(p, click.Option) and p.name == "output"
                       and not p.is_flag), None)
        if output is None:
            raise BatchUsageError(f"{name!r} writes no output file (it has no OUTPUT or -o), "
                                  "so it cannot run in a batch")
        output_option = ([o for o in output.opts if o.startswith("--")] or output.opts)[0]
    passing = {}  # every spelling of an option that passes through, with the values it takes
    for p in command.params:
        if isinstance(p, click.Option) and not (p.name == "force" or output_option in p.opts):
            for o in p.opts + p.secondary_opts:
                passing[o] = 0 if (p.is_flag or p.count) else p.nargs
    return FileCommand(name, spec, output_option, any(p.name == "force" for p in command.params), passing)


def check(command: click.Command, fc, job, options: list[str]) -> None:
    """Parse one job's argv as ``command`` would (types, choices, files that must exist), so
    that bad usage is one exit 2 before any job runs."""
    from mocapctl.batch.errors import BatchUsageError

    try:
        ctx = command.make_context(f"mocapctl {fc.name}", fc.argv(job, options))
        ctx.close()
    except click.UsageError as e:
        raise BatchUsageError(f"{fc.name}: {e.format_message()}") from None


def _finite(_ctx, param, value):
    if value != value:  # NaN passes every range check
        raise click.BadParameter("nan is not a number of seconds", param=param)
    return value


@click.command("batch", context_settings={"ignore_unknown_options": True})
@click.argument("command", metavar="COMMAND")
@click.argument("args", nargs=-1, type=click.UNPROCESSED, metavar="INPUTS... [OPTIONS]")
@click.option("-o", "--output", "template", required=True, metavar="TEMPLATE",
              help="Each take's output, named by fields of its input: " + _FIELDS
                   + " (out/{stem}.trc, {parent}/{stem}.mp4, out/{relpath}.trc keeps the tree).")
@click.option("--from-list", type=click.File("rb"), metavar="FILE",
              help="Read input paths from FILE, one a line ('-': stdin; '#' comments).")
@click.option("-j", "--jobs", type=click.IntRange(min=1), metavar="N",
              help="Worker processes of the local Dask cluster (default: one per core); 1: the "
                   "takes run one after another in this process, no cluster.")
@click.option("--scheduler", metavar="ADDRESS",
              help="Run on an existing Dask cluster (tcp://HOST:8786, tls://HOST:8786) instead of a local "
                   "one; its workers need mocapctl installed and must see the same paths; its "
                   "security is its owner's (docs/batch.md).")
@click.option("--manifest", metavar="FILE",
              help="The JSON-lines record of the takes (default: mocapctl-batch.jsonl in the "
                   "folder of the outputs).")
@click.option("--retry-failed", is_flag=True,
              help="Also run the takes the manifest records as failed (by default they wait).")
@click.option("--take-timeout", type=click.FloatRange(min=0, max=1e6), default=3600, show_default=True,
              callback=_finite, metavar="SECONDS",
              help="A take that runs longer fails (its worker is restarted) and the batch goes on; "
                   "0: no limit.")
@force_opt
@click.option("-q", "--quiet", is_flag=True, help="No progress bar and no summary when all went well.")
@click.option("--dashboard", is_flag=True, help="Print the URL of Dask's dashboard (needs bokeh).")
@click.pass_context
def batch(ctx, command, args, template, from_list, jobs, scheduler, manifest, retry_failed, take_timeout,
          force, quiet, dashboard):
    """Run COMMAND (convert, render, fk, a filter: any command with an input and an
    output file) on every input, each output named by TEMPLATE. Every option
    that is not batch's own goes to COMMAND.

    \b
      mocapctl batch convert 'cmu/**/*.bvh' -o 'out/{relpath}.trc' --from-units cm
      mocapctl batch render 'takes/*.bvh' -o 'video/{stem}.mp4' --size 1280x720 --jobs 2
      mocapctl batch convert --from-list todo.txt -o '{parent}/{stem}.c3d' \\
          --scheduler tcp://head:8786

    Each take runs the same code as the single command, in Dask worker
    processes that import once; outputs are byte for byte what the command
    writes alone. An output a done take of the same command line made, and
    unchanged since, is skipped (unless --force); one that exists otherwise
    is not replaced, and said so (--force replaces it); a take that failed
    before waits for --retry-failed; the manifest records every take (input,
    output, its size and mtime, options, version, status, seconds, error),
    and one run at a time holds it. Ctrl-C starts nothing new, lets running
    takes finish and leaves a manifest that resumes; SIGTERM abandons them at
    once; a take over --take-timeout fails and the batch goes on. Exit 0 when
    every take is done, 1 when any failed or was not replaced, 2 for bad
    usage, 130/143 when interrupted.
    """
    from mocapctl.batch import manifest as mf
    from mocapctl.batch.errors import BatchUsageError
    from mocapctl.batch.progress import StderrReporter, summary_line
    from mocapctl.batch.runner import Options, run
    from mocapctl.batch.takes import check_manifest, expand, plan, read_list_file, template_folder

    group = ctx.parent.command if ctx.parent is not None else None
    target = group.get_command(ctx.parent, command) if isinstance(group, click.Group) else None
    if target is None or command == "batch":
        raise BatchUsageError(f"no command {command!r} to run in a batch")
    if scheduler:
        from mocapctl.batch.engine import check_scheduler

        check_scheduler(scheduler)
    fc = file_command(command, target, _spec(target))
    inputs, options = fc.split(list(args))
    listed = read_list_file(from_list, from_list.name) if from_list is not None else []
    if not inputs and from_list is None:
        raise BatchUsageError("no INPUTS: give files, globs ('cmu/**/*.bvh') or --from-list FILE")
    listing = [from_list.name] if from_list is not None and from_list.name not in ("-", "<stdin>") else []
    planned = plan(expand(inputs, listed), template, listing)
    if not planned:
        raise BatchUsageError("--from-list names no file")
    check(target, fc, planned[0], options)
    path = manifest or mf.default_path(template_folder(template))
    check_manifest(path, planned, listing)
    opts = Options(workers=jobs, scheduler=scheduler, manifest=path, force=force,
                   retry_failed=retry_failed, dashboard=dashboard, take_timeout=take_timeout)
    summary = run(fc, planned, options, opts, path,
                  StderrReporter(command, bar=not quiet and sys.stderr.isatty()))
    if summary.exit_code or not quiet:
        click.echo(f"mocapctl batch: {summary_line(summary)}", err=True)
    if summary.exit_code:
        raise click.exceptions.Exit(summary.exit_code)
