"""``mocapctl.messages.run``: a click command run in this process as its exit code and one line.

The CLI edge (``mocapctl.cli.main``) runs the ``mocapctl`` group through it and prints the
line; ``mocapctl batch`` runs each job's command through it and records the line and code.
So the two agree by construction, and these tests pin what ``run`` gives.
"""

from __future__ import annotations

import click
import pytest

from mocapctl import signals
from mocapctl.messages import run
from tests.support.cli import main_cli
from tests.support.paths import DATA


def _command(body):
    @click.command("demo")
    @click.pass_context
    def demo(ctx):
        return body(ctx)

    return demo


def test_a_command_that_ends_well_is_its_code_and_no_line():
    assert run(_command(lambda ctx: None), [], "mocapctl demo") == (0, None)
    assert run(_command(lambda ctx: 3), [], "mocapctl demo") == (3, None)
    assert run(_command(lambda ctx: ctx.exit(4)), [], "mocapctl demo") == (4, None)


def test_a_typed_error_is_its_exit_code_and_the_line_the_cli_prints(tmp_path):
    from mocapctl.commands.convert import convert

    missing = str(tmp_path / "missing.bvh")
    code, line = run(convert, [missing, str(tmp_path / "out.trc")], "mocapctl convert")
    assert code == 2 and line.startswith(missing)
    single = main_cli("convert", missing, str(tmp_path / "out.trc"))
    assert (single.returncode, single.stderr.decode()) == (code, f"mocapctl: error: {line}\n")


def test_the_hint_of_a_file_cut_short_names_the_option_of_the_command_run(tmp_path):
    from mocapctl.commands.convert import convert
    from mocapctl.commands.info import info

    cut = tmp_path / "cut.bvh"
    data = (DATA / "walk.bvh").read_bytes()
    cut.write_bytes(data[: len(data) // 2].rsplit(b"\n", 1)[0] + b"\n")
    code, line = run(convert, [str(cut), str(tmp_path / "out.ndjson")], "mocapctl convert")
    assert code == 1 and "--partial reads the" in line
    code, line = run(info, [str(cut)], "mocapctl info")  # info has no --partial
    assert code == 1 and f"'{cut}?partial=yes' reads the" in line
    single = main_cli("convert", str(cut), str(tmp_path / "out.ndjson"))  # the group: its subcommand's
    assert single.returncode == 1 and "--partial reads the" in single.stderr.decode()


def test_a_click_usage_error_is_its_code_and_its_first_line():
    from mocapctl.commands.convert import convert

    assert run(convert, ["a.bvh"], "mocapctl convert") == (2, "Missing argument 'OUTPUT'.")


def test_an_error_no_type_tells_is_no_code_and_an_internal_error_line():
    def boom(ctx):
        raise RuntimeError("boom\nand more")

    assert run(_command(boom), [], "mocapctl demo") == (None, "internal error: RuntimeError: boom")
    with pytest.raises(RuntimeError, match="boom"):
        run(_command(boom), [], "mocapctl demo", debug=True)


def test_a_signal_is_raised_for_the_caller_not_made_a_line():
    def ctrl_c(ctx):
        raise signals.Terminated(15)

    def waiting(ctx):
        raise signals.Interrupted(15)

    with pytest.raises(signals.Terminated):  # click's Abort of it becomes the KeyboardInterrupt again
        run(_command(ctrl_c), [], "mocapctl demo")
    with pytest.raises(signals.Interrupted):
        run(_command(waiting), [], "mocapctl demo")
