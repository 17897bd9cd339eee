"""Run a batch: choose what is to do, run each job as the single command would, record it.

A job (:class:`.takes.Job`) is one take of the batch: an input and the output
the template names for it. :func:`run_job` is the whole work of one job, in a
worker or in this process: the command's own click object, run in-process with
the argv a user would type, through the CLI edge's own :func:`mocapctl.messages.run`,
so a job's output is byte for byte what ``mocapctl COMMAND ...`` writes, and
its failure is the exit code and one line the single command ends with. It
installs no signal handler (Dask runs it outside the main thread, where
``mocapctl.signals`` leaves handlers alone); what the command says on stderr
(convert's notes) is kept as the job's notes.

:func:`run` is the loop: it takes the manifest's lock (a second run on
it stops at once), skips a job whose output is the one a done job of
the same command line made (unless ``force``), keeps an output that exists
but is not (it says why; ``force`` replaces it), lets jobs recorded as
failed wait for ``retry_failed``; the first
job to do runs here, in the parent, which compiles (or loads) the numba
kernels into the cache before any worker starts (concurrent cache writes
can crash numba); the rest go to the workers of :mod:`.engine`, at most as
many at once as it has slots, so that Ctrl-C finds only running jobs in
flight: nothing new starts, the running ones finish and are recorded (a
second Ctrl-C abandons them), and the manifest resumes. SIGTERM (and every
other stopping signal) abandons them at once.

A job has ``take_timeout`` seconds (in a worker: the worker process is
restarted under it; in this process: :class:`mocapctl.signals.TimeLimit` is raised in it);
over the limit it is failed and the run goes on. Every job's temporaries
are tagged with the run and the job (:func:`mocapctl.files.tagged_temporaries`),
so those a killed or abandoned job left are removed by name, and no other.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import os
import secrets
import signal
import tempfile
import threading
import time
from collections import deque
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, field

from mocapctl import messages, signals
from mocapctl.files import remove_temporaries, tagged_temporaries
from mocapctl.batch import manifest as mf
from mocapctl.batch.command import FileCommand
from mocapctl.batch.takes import Job

WARM_TRIES = 5  # takes tried in the parent for one that succeeds
KEPT_SHOWN = 10  # outputs not replaced named one by one; the rest counted
TAKE_TIMEOUT = 3600.0  # seconds a take may run (--take-timeout; 0: no limit)
_COMMANDS: dict = {}


def load_command(spec: str):
    """The click command ``module:attribute``, imported once per process."""
    cmd = _COMMANDS.get(spec)
    if cmd is None:
        module, attr = spec.split(":")
        cmd = _COMMANDS[spec] = getattr(importlib.import_module(module), attr)
    return cmd


def run_job(spec: str, argv: list[str], tag: str = "") -> dict:
    """Run ``mocapctl <command> ARGV`` in this process: ``{"code", "error", "seconds", "notes"}``.

    On the main thread a signal (Ctrl-C) stops the job and is raised again
    (KeyboardInterrupt, or :class:`mocapctl.signals.Terminated`), as the
    single command would exit 130/143. ``tag`` names the job's temporaries
    (``.mocapctl-TAG-*``).
    """
    cmd = load_command(spec)
    notes = io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stderr(notes), tagged_temporaries(tag):
        try:  # a job's failure is recorded (its code, the edge's one line), the batch goes on
            code, error = messages.run(cmd, argv, f"mocapctl {cmd.name}")
        except signals.Interrupted as e:
            raise signals.Terminated() if e.signum == signal.SIGTERM else KeyboardInterrupt() from None
    code = 1 if code is None else code  # an internal error
    if code >= signals.EXIT_SIGNAL_BASE and threading.current_thread() is threading.main_thread():
        raise signals.Terminated() if code == signals.EXIT_SIGNAL_BASE + signal.SIGTERM else KeyboardInterrupt()
    if code and error is None:
        error = f"exit status {code}"
    return {"code": code, "error": error, "seconds": time.perf_counter() - start,
            "notes": [messages.printable(line) for line in notes.getvalue().splitlines() if line.strip()]}


def _over_time(limit: float, seconds: float) -> dict:
    return {"code": 1, "error": f"stopped: the take ran longer than {limit:g} s (--take-timeout)",
            "seconds": seconds, "notes": []}


def run_here(spec: str, argv: list[str], tag: str, limit: float) -> dict:
    """:func:`run_job` in this process, stopped after ``limit`` seconds (0: no limit)."""
    start = time.perf_counter()
    try:
        with signals.time_limit(limit):
            return run_job(spec, argv, tag)
    except signals.TimeLimit:
        return _over_time(limit, time.perf_counter() - start)


@dataclass
class Options:
    workers: int | None = None     # worker processes of the local cluster, --jobs (default: one per core)
    scheduler: str | None = None   # tcp://HOST:PORT of an existing Dask scheduler
    manifest: str | None = None    # default: mocapctl-batch.jsonl in the outputs' folder
    force: bool = False            # run every take, replacing outputs
    retry_failed: bool = False     # also run the takes the manifest records as failed
    dashboard: bool = False        # say where Dask's dashboard is
    take_timeout: float = TAKE_TIMEOUT  # seconds a take may run (0: no limit)


@dataclass
class Summary:
    total: int = 0
    done: int = 0
    skipped: int = 0
    failed: int = 0
    held: int = 0                  # failed in an earlier run, not retried (no --retry-failed)
    kept: int = 0                  # the output exists, not made by this command line: not replaced
    interrupted: int = 0           # 130 / 143 when SIGINT / SIGTERM stopped the run
    manifest: str = ""
    seconds: float = 0.0
    failures: list = field(default_factory=list)   # (job, error), this run's

    @property
    def exit_code(self) -> int:
        return self.interrupted or (1 if (self.failed or self.held or self.kept) else 0)


class Reporter:
    """What the run tells as it goes; the command draws it (a progress bar, one line per failure)."""

    def started(self, summary: Summary, todo: int) -> None: ...
    def finished(self, job: Job, rec: dict, summary: Summary) -> None: ...
    def tick(self, summary: Summary) -> None: ...
    def say(self, text: str) -> None: ...
    def close(self) -> None: ...


def select(cmd_name: str, jobs: list[Job], options: list[str], previous: dict, force: bool,
           retry_failed: bool):
    """(to do, skipped, kept, held): skipped, a job whose output is the one a done job of this
    command line made (:func:`.manifest.why_not_made`), as (job, its record); kept, one whose
    output exists and is not, as (job, why), left alone; held, one that failed before and is
    not to be retried."""
    todo, skipped, kept, held = [], [], [], []
    for t in jobs:
        prev = previous.get(mf.key(t.output))
        if force:
            todo.append(t)
        elif os.path.exists(t.output):
            why = mf.why_not_made(prev, cmd_name, options, t.input, t.output)
            (kept if why else skipped).append((t, why or prev))
        elif prev is not None and prev["status"] == "failed" and not retry_failed:
            held.append(t)
        else:
            todo.append(t)
    return todo, skipped, kept, held


def run(cmd: FileCommand, jobs: list[Job], options: list[str], opts: Options,
        manifest_path: str, reporter: Reporter | None = None) -> Summary:
    reporter = reporter or Reporter()
    start = time.perf_counter()
    summary = Summary(total=len(jobs), manifest=manifest_path)
    if opts.scheduler:  # a scheduler where nothing listens fails before anything is written
        from mocapctl.batch.engine import probe

        probe(opts.scheduler)
    manifest = mf.Manifest(manifest_path)
    previous = manifest.open()  # the lock first: nothing is read or written without it
    stack = contextlib.ExitStack()  # the engine, entered below
    engine = None
    try:
        for note in manifest.notes:
            reporter.say(note)
        todo, skipped, kept, held = select(cmd.name, jobs, options, previous, opts.force, opts.retry_failed)
        if todo and opts.scheduler:  # reached before anything is written or run: a wrong address fails at once
            engine = _open_engine(stack, opts, reporter)
        summary.held, summary.kept, summary.skipped = len(held), len(kept), len(skipped)
        for t, prev in skipped:
            manifest.append(mf.skipped(prev, cmd.name, options, t.input, t.output))
        for t, why in kept[:KEPT_SHOWN]:
            reporter.say(f"not replaced: {t.output} exists, but {why} (--force replaces it)")
        if len(kept) > KEPT_SHOWN:
            reporter.say(f"not replaced: {len(kept) - KEPT_SHOWN} more outputs that exist")
    except BaseException:
        stack.close()
        manifest.close()
        raise
    reporter.started(summary, len(todo))

    def finish(job: Job, out: dict) -> None:
        rec = mf.record(cmd.name, options, job.input, job.output, "done" if out["code"] == 0 else "failed",
                        out["seconds"], out["error"], out["code"] or None)
        if out["notes"]:
            rec["notes"] = out["notes"]
        manifest.append(rec)
        if out["code"] == 0:
            summary.done += 1
        else:
            summary.failed += 1
            summary.failures.append((job, out["error"]))
        reporter.finished(job, rec, summary)

    queue = deque(todo)
    run_id = secrets.token_hex(4)
    tags = {t: f"{run_id}-{i}" for i, t in enumerate(todo)}  # names of each job's temporaries
    folders = sorted({os.path.dirname(os.path.abspath(t.output)) for t in todo})
    try:
        with stack:
            for folder in folders:
                os.makedirs(folder, exist_ok=True)
            # in this process until one job is done: the numba kernels it needs are then in the
            # cache before a worker starts (a job that fails may not have reached them); all of
            # them with --jobs 1 on no cluster (this process is that one worker, already warm)
            alone = opts.workers == 1 and not opts.scheduler
            tries = 0
            while queue and (alone or tries < WARM_TRIES):
                job = queue.popleft()
                out = run_here(cmd.spec, cmd.argv(job, options, opts.force), tags[job], opts.take_timeout)
                finish(job, out)
                tries += 1
                if out["code"] == 0 and not alone:
                    break
            if queue:
                _dispatch(engine or _open_engine(stack, opts, reporter), cmd, queue, options, opts,
                          tags, finish, summary, reporter)
    except KeyboardInterrupt as e:  # SIGINT, or SIGTERM as mocapctl.signals.Terminated
        summary.interrupted = signals.EXIT_SIGNAL_BASE + int(getattr(e, "signum", signal.SIGINT))
    finally:
        summary.seconds = time.perf_counter() - start
        reporter.close()
        for folder in folders + [tempfile.gettempdir()]:  # (an output written in place: in the temp folder)
            remove_temporaries(folder, run_id)  # of jobs killed, retried, timed out, abandoned
        manifest.compact([t.output for t in jobs])
    return summary


def _open_engine(stack: contextlib.ExitStack, opts: Options, reporter: Reporter):
    from mocapctl.batch.engine import open_engine

    engine = stack.enter_context(open_engine(opts.workers, opts.scheduler, opts.dashboard))
    if opts.dashboard:
        reporter.say(f"dashboard: {engine.dashboard}" if engine.dashboard else
                     "no dashboard: it needs the Python package 'bokeh' on the scheduler")
    return engine


def _dispatch(engine, cmd, queue, options, opts, tags, finish, summary, reporter) -> None:
    inflight: dict = {}  # future -> (job, when it was handed out)

    def collect() -> None:
        done, _ = wait(list(inflight), timeout=0.5, return_when=FIRST_COMPLETED)
        for f in done:
            engine.forget(f)
            finish(inflight.pop(f)[0], _outcome(f))
        now = time.monotonic()
        for f, (job, started) in list(inflight.items()):
            if opts.take_timeout and now - started > opts.take_timeout and not f.done():
                del inflight[f]
                engine.stop(f)  # its worker restarted: the job stops using the CPU
                remove_temporaries(os.path.dirname(os.path.abspath(job.output)), tags[job])
                finish(job, _over_time(opts.take_timeout, now - started))

    try:
        while queue or inflight:
            while queue and len(inflight) < engine.slots:
                job = queue.popleft()
                future = engine.submit(run_job, cmd.spec, cmd.argv(job, options, opts.force), tags[job])
                inflight[future] = (job, time.monotonic())
            collect()
            reporter.tick(summary)
    except KeyboardInterrupt as first:
        queue.clear()
        stop = first
        if inflight and not isinstance(first, signals.Terminated):  # Ctrl-C: let them finish
            reporter.say(f"interrupted: letting {len(inflight)} running take(s) finish "
                         "(Ctrl-C again to abandon them)")
            try:
                while inflight:
                    collect()
            except KeyboardInterrupt as again:
                stop = again
        for f in [f for f in inflight if f.done()]:  # what came back before it stopped is recorded
            engine.forget(f)
            finish(inflight.pop(f)[0], _outcome(f))
        if inflight:
            engine.cancel(list(inflight))
            reporter.say(f"abandoned {len(inflight)} running take(s): not in the manifest")
        raise stop from None


def _outcome(future) -> dict:
    """A future's result; a job whose worker died is a failure of its own."""
    try:
        return future.result()
    except Exception as e:  # noqa: BLE001 - the worker, not the job, failed: record it, go on
        return {"code": 1, "error": f"the worker failed: {type(e).__name__}: {messages.message(e)}",
                "seconds": 0.0, "notes": []}
