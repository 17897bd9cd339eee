"""``mocapctl batch`` : its plan, its manifest and its output names .

Most runs here are ``--jobs 1`` through the CLI edge in this process (no
cluster: the takes run one after another here), on takes of a few frames;
the one test that needs two runs at once starts the first as a process.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import subprocess
import time
from pathlib import Path

from mocapctl.batch import manifest as mf
from mocapctl.batch.takes import Source, plan
from tests.support import memory
from tests.support.cli import checkout_env, main_cli, mocapctl_argv
from tests.support.takes import bvh_takes

FROM_UNITS = ["--from-units", "cm"]




def _batch(*args: str):
    """``mocapctl batch convert ARGS --from-units cm --jobs 1`` in this process."""
    return main_cli("batch", "convert", *args, *FROM_UNITS, "--jobs", "1")


def _records(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()]


def _one_line(stderr: bytes) -> str:
    text = stderr.decode()
    assert text.count("\n") == 1 and text.endswith("\n"), text
    return text


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# ---- 1. the manifest is no input and no output -------------------------------------------------

def test_a_manifest_that_names_an_input_or_a_planned_output_is_refused_before_any_take_runs(tmp_path):
    src = bvh_takes(tmp_path / "in", ["a.bvh", "b.bvh"])
    pattern, template = str(tmp_path / "in" / "*.bvh"), str(tmp_path / "out" / "{stem}.trc")
    (tmp_path / "link.bvh").symlink_to(src[0])
    (tmp_path / "outlink").symlink_to(tmp_path / "out", target_is_directory=True)
    before = _snapshot(tmp_path / "in")
    cases = [
        (str(src[0]), "is an input of this run"),
        (str(tmp_path / "link.bvh"), "is an input of this run"),                # a symlink to an input
        (str(tmp_path / "out" / "b.trc"), "is the output of"),                   # an output still to be made
        (str(tmp_path / "outlink" / "b.trc"), "is the output of"),               # the same, through a symlink
    ]
    for manifest, text in cases:
        r = _batch(pattern, "-o", template, "--manifest", manifest)
        assert r.returncode == 2, (manifest, r.stderr)
        assert text in _one_line(r.stderr) and "--manifest" in r.stderr.decode()
        assert _snapshot(tmp_path / "in") == before
        assert not (tmp_path / "out").exists()
    listing = tmp_path / "todo.txt"
    listing.write_text(f"{src[1]}\n")
    r = main_cli("batch", "convert", "--from-list", str(listing), "-o", template, "--manifest", str(listing),
                 *FROM_UNITS, "--jobs", "1")
    assert r.returncode == 2 and "is the --from-list file" in _one_line(r.stderr)
    assert listing.read_text() == f"{src[1]}\n"
    # an output that exists already, replaced with --force: the manifest may not be it either
    made = _batch(pattern, "-o", template)
    assert made.returncode == 0, made.stderr
    outputs = _snapshot(tmp_path / "out")
    r = _batch(pattern, "-o", template, "--force", "--manifest", str(tmp_path / "outlink" / "a.trc"))
    assert r.returncode == 2 and "is the output of" in _one_line(r.stderr)
    assert _snapshot(tmp_path / "out") == outputs


# ---- 2. skip only what a done take of this command line made ------------------------------------

def test_only_an_output_a_done_take_of_the_same_command_line_made_is_skipped(tmp_path):
    bvh_takes(tmp_path / "in", ["a.bvh", "b.bvh"])
    pattern, out = str(tmp_path / "in" / "*.bvh"), tmp_path / "out"
    template, manifest = str(out / "{stem}.trc"), out / mf.NAME
    first = _batch(pattern, "-o", template)
    assert first.returncode == 0, first.stderr
    made = {r["output"]: r for r in _records(manifest)}
    whole = (out / "a.trc").read_bytes()

    # a rerun with the same command line skips both, and so does the one after it
    for _ in range(2):
        again = _batch(pattern, "-o", template)
        assert again.returncode == 0 and b"0 done, 2 skipped, 0 failed" in again.stderr, again.stderr
        assert [r["status"] for r in _records(manifest)] == ["skipped", "skipped"]

    # a truncated output is not skipped, not recorded as skipped, and not replaced without --force
    os.truncate(out / "a.trc", 10)
    cut = _batch(pattern, "-o", template)
    assert cut.returncode == 1, cut.stderr
    assert f"not replaced: {out / 'a.trc'} exists, but it changed since it was made (size 10, recorded " \
           f"{len(whole)})".encode() in cut.stderr
    assert b"1 not replaced" in cut.stderr
    rec = {r["output"]: r for r in _records(manifest)}[str(out / "a.trc")]
    assert rec["size"] == made[str(out / "a.trc")]["size"] == len(whole) and rec["status"] != "failed"
    assert (out / "a.trc").stat().st_size == 10

    # other options (they shape the output): nothing is skipped
    other = _batch(pattern, "-o", template, "--precision", "2")
    assert other.returncode == 1, other.stderr
    assert other.stderr.count(b"it was made with other options") == 2
    assert b"0 done, 0 skipped" in other.stderr and b"2 not replaced" in other.stderr
    # --force makes them with these options; then a rerun of that command line skips them
    forced = _batch(pattern, "-o", template, "--precision", "2", "--force")
    assert forced.returncode == 0 and b"2 done" in forced.stderr, forced.stderr
    assert (out / "a.trc").read_bytes() != whole
    assert _batch(pattern, "-o", template, "--precision", "2").returncode == 0
    assert [r["status"] for r in _records(manifest)] == ["skipped", "skipped"]


def test_an_output_the_manifest_does_not_know_is_not_taken_for_done(tmp_path):
    bvh_takes(tmp_path / "in", ["a.bvh"])
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "a.trc").write_bytes(b"someone else's file\n")
    r = _batch(str(tmp_path / "in" / "*.bvh"), "-o", str(tmp_path / "out" / "{stem}.trc"))
    assert r.returncode == 1 and b"the manifest has no record of it (--force replaces it)" in r.stderr
    assert (tmp_path / "out" / "a.trc").read_bytes() == b"someone else's file\n"


# ---- 3. no output is an input; no two takes write one file -------------------------------------

def test_a_planned_output_that_is_an_input_of_the_same_run_is_refused_naming_both(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # where the manifest of '{parent}/...' would go
    src = bvh_takes(tmp_path / "d", ["a.bvh", "a_n.bvh"])
    before = _snapshot(tmp_path / "d")
    r = main_cli("batch", "convert", str(tmp_path / "d" / "*.bvh"), "-o", "{parent}/{stem}_n.bvh", "--force",
                 "--jobs", "1")
    assert r.returncode == 2, r.stderr
    line = _one_line(r.stderr)
    assert str(src[0]) in line and str(src[1]) in line and "is an input of this run" in line
    assert _snapshot(tmp_path / "d") == before


def test_two_takes_planned_to_one_file_through_a_symlinked_folder_are_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    a, b = bvh_takes(tmp_path / "d1", ["a.bvh"])[0], bvh_takes(tmp_path / "d2", ["a.bvh"])[0]
    (tmp_path / "d1" / "out").mkdir()
    (tmp_path / "d2" / "out").symlink_to(tmp_path / "d1" / "out", target_is_directory=True)
    r = main_cli("batch", "convert", str(a), str(b), "-o", "{parent}/out/{stem}.trc", *FROM_UNITS, "--jobs", "1")
    assert r.returncode == 2 and "would both write" in _one_line(r.stderr), r.stderr
    assert not any((tmp_path / "d1" / "out").iterdir())


# ---- 4. one run at a time on a manifest ---------------------------------------------------------

def test_a_batch_on_a_manifest_another_run_holds_exits_1_at_once_and_writes_nothing(tmp_path):
    bvh_takes(tmp_path / "in", ["a.bvh"])
    out = tmp_path / "out"
    out.mkdir()
    manifest = out / mf.NAME
    manifest.write_bytes(b'{"input": "x.bvh", "output": "x.trc", "status": "failed"}\n')
    with open(manifest, "ab") as held:  # what a running batch holds
        fcntl.flock(held.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        start = time.monotonic()
        r = _batch(str(tmp_path / "in" / "*.bvh"), "-o", str(out / "{stem}.trc"))
        seconds = time.monotonic() - start
    assert r.returncode == 1, r.stderr
    assert "another batch is running on this manifest" in _one_line(r.stderr) and str(manifest) in r.stderr.decode()
    assert seconds < 30
    assert manifest.read_bytes() == b'{"input": "x.bvh", "output": "x.trc", "status": "failed"}\n'
    assert sorted(p.name for p in out.iterdir()) == [mf.NAME]


def test_two_batches_at_once_on_one_manifest_the_second_stops_and_the_first_s_manifest_is_right(tmp_path):
    n = 8
    bvh_takes(tmp_path / "in", [f"t{i}.bvh" for i in range(n)], frames=300)
    out = tmp_path / "out"
    args = ["batch", "convert", str(tmp_path / "in" / "*.bvh"), "-o", str(out / "{stem}.trc"), *FROM_UNITS,
            "--jobs", "1"]
    first = subprocess.Popen(mocapctl_argv(*args), env=checkout_env(), stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and first.poll() is None:
            if (out / mf.NAME).exists() and (out / mf.NAME).read_bytes().count(b"\n") >= 1:
                break
            time.sleep(0.02)
        assert first.poll() is None, "the first batch ended before the second started"
        second = main_cli(*args)
        running = first.poll() is None
        _, stderr = first.communicate(timeout=300)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait(30)
    assert running, "the second batch did not stop while the first ran"
    assert second.returncode == 1 and "another batch is running" in _one_line(second.stderr)
    assert first.returncode == 0, stderr
    assert [r["status"] for r in _records(out / mf.NAME)] == ["done"] * n
    assert len(list(out.glob("*.trc"))) == n


# ---- 16. a template's format specs ------------------------------------------------------------------

def test_a_template_whose_format_spec_or_conversion_cannot_name_a_file_is_exit_2_at_once(tmp_path):
    bvh_takes(tmp_path / "in", ["a.bvh"])
    for field in ("{stem:d}", "{stem!z}", "{stem:,}", "{stem:=9}", "{stem:{ext}}"):
        r = _batch(str(tmp_path / "in" / "*.bvh"), "-o", str(tmp_path / "o" / f"{field}.trc"))
        assert r.returncode == 2, (field, r.stderr)
        line = _one_line(r.stderr)
        assert line.startswith("mocapctl: error: -o '") and field in line, line
        assert "internal" not in line and "Traceback" not in line
    assert not (tmp_path / "o").exists()


# ---- 17. a damaged manifest -------------------------------------------------------------------

def test_a_manifest_line_cut_inside_a_multibyte_character_is_ignored_and_the_run_resumes(tmp_path):
    bvh_takes(tmp_path / "in", ["wälk.bvh", "läuf.bvh"])
    pattern, out = str(tmp_path / "in" / "*.bvh"), tmp_path / "out"
    template, manifest = str(out / "{stem}.trc"), out / mf.NAME
    assert _batch(pattern, "-o", template).returncode == 0
    line = manifest.read_bytes().splitlines(keepends=True)[0]
    cut = line[:line.index("ä".encode()) + 1]  # the first byte of 'ä' only: a run killed mid-append
    with open(manifest, "ab") as fp:
        fp.write(cut)
    r = _batch(pattern, "-o", template)
    assert r.returncode == 0 and b"0 done, 2 skipped" in r.stderr, r.stderr
    assert b"ignored" not in r.stderr  # a torn last line is no news
    assert [rec["status"] for rec in _records(manifest)] == ["skipped", "skipped"]

    # a damaged line anywhere else is ignored with a note naming the manifest and the line
    lines = manifest.read_bytes().splitlines(keepends=True)
    manifest.write_bytes(lines[0] + cut + b"\n" + lines[1])
    r = _batch(pattern, "-o", template)
    assert r.returncode == 0, r.stderr
    assert f"mocapctl batch: {manifest}:2: not UTF-8: ignored".encode() in r.stderr
    assert b"0 done, 2 skipped" in r.stderr
    assert len(_records(manifest)) == 2  # and the rewrite left it out


def test_a_record_appended_after_a_torn_line_starts_a_line_of_its_own(tmp_path):
    path = tmp_path / mf.NAME
    path.write_bytes(b'{"input": "w\xc3\xa4lk.bvh", "output": "a.trc", "status": "done"}\n{"input": "l\xc3')
    m = mf.Manifest(str(path))
    assert set(m.open()) == {mf.key("a.trc")} and m.notes == []
    m.append(mf.record("convert", [], "b.bvh", str(tmp_path / "b.trc"), "failed", 0.1, "bad", 2))
    m.close()
    contents = mf.read(str(path))
    assert set(contents.records) == {mf.key("a.trc"), mf.key(str(tmp_path / "b.trc"))}
    assert contents.notes == [] and contents.torn is None


# ---- 22. bounded names, bounded manifest lines ----------------------------------------------------

def test_a_template_naming_a_path_no_file_system_takes_is_refused_without_building_it(tmp_path):
    bvh_takes(tmp_path / "in", ["a.bvh"])
    pattern = str(tmp_path / "in" / "*.bvh")
    with memory.traced() as mem:
        r = _batch(pattern, "-o", str(tmp_path / "o" / "{stem:>5000000}.trc"))
    assert r.returncode == 2 and "beyond the longest path (4096 bytes)" in _one_line(r.stderr)
    assert mem.peak < 2_000_000, mem.peak  # the 5 MB name was never made
    deep = "/".join(["{stem:>200}"] * 21)  # every name fits, the path (4,221 bytes) does not
    for template, text in ((str(tmp_path / "o" / "{stem:>300}.trc"), "beyond the longest file name (255 bytes)"),
                           (str(tmp_path / "o" / deep), "beyond the longest path (4096 bytes)")):
        r = _batch(pattern, "-o", template)
        assert r.returncode == 2 and text in _one_line(r.stderr), r.stderr
    assert not (tmp_path / "o").exists()
    ok = plan([Source("a.bvh", ".")], "o/{stem:>251}.trc")[0].output  # 255 bytes: the longest name
    assert len(os.path.basename(ok)) == 255


def test_reading_a_manifest_holds_no_more_than_its_line_limit(tmp_path):
    path = tmp_path / mf.NAME
    good = json.dumps({"input": "a.bvh", "output": "a.trc", "status": "done"}).encode() + b"\n"
    with open(path, "wb") as fp:
        fp.write(b'{"input": "' + b"x" * (24 << 20) + b'"}\n')  # 24 MB on one line
        fp.write(good)
    with memory.traced() as mem:
        records = mf.load(str(path))
    assert set(records) == {mf.key("a.trc")}
    assert mem.peak < 4 << 20, mem.peak  # a few MiB: the line limit, not the 24 MB line
    contents = mf.read(str(path))
    assert contents.notes == [f"{path}:1: longer than {mf.LINE_LIMIT} bytes: ignored "
                              "(the manifest is rewritten without it at the end of this run)"]


def test_a_record_with_more_notes_than_a_line_holds_is_cut_to_fit_and_reads_back(tmp_path):
    rec = mf.record("convert", [], "a.bvh", "a.trc", "done", 0.1)
    rec["notes"] = [f"note {i}: " + "n" * 1000 for i in range(5000)]  # 5 MB of notes
    data = mf.line(rec)
    assert len(data) <= mf.LINE_LIMIT and data.endswith(b"\n")
    back = json.loads(data)
    assert back["notes"][:3] == rec["notes"][:3] and back["notes"][-1].endswith("more lines not kept")
    path = tmp_path / mf.NAME
    path.write_bytes(data)
    assert mf.read(str(path)).records[mf.key("a.trc")]["status"] == "done"


def test_a_manifest_replaced_between_its_open_and_its_lock_is_opened_again(tmp_path, monkeypatch):
    """Another run's rewrite (a rename over the manifest) can come between this run's open and
    its flock: the lock would be on a file no longer there, so the run opens the new one."""
    path = tmp_path / mf.NAME
    path.write_bytes(b'{"input": "a.bvh", "output": "old.trc", "status": "done"}\n')
    real, calls = fcntl.flock, []

    def rewritten_meanwhile(fd, op):
        calls.append(os.fstat(fd).st_ino)
        if len(calls) == 1:
            (tmp_path / "new").write_bytes(b'{"input": "a.bvh", "output": "new.trc", "status": "done"}\n')
            os.replace(tmp_path / "new", path)
        return real(fd, op)

    monkeypatch.setattr(mf.fcntl, "flock", rewritten_meanwhile)
    m = mf.Manifest(str(path))
    assert set(m.open()) == {mf.key("new.trc")}
    m.append(mf.record("convert", [], "b.bvh", "b.trc", "failed", 0.1, "bad", 2))
    m.close()
    assert len(calls) == 2 and calls[1] == path.stat().st_ino
    assert set(mf.load(str(path))) == {mf.key("new.trc"), mf.key("b.trc")}


# ---- red team: what else a run reads, and a manifest that is no file ----------------------------

def test_an_output_that_is_the_from_list_file_is_refused_even_with_force(tmp_path):
    src = bvh_takes(tmp_path / "in", ["a.bvh"])[0]
    listing = tmp_path / "in" / "a.trc"  # the list, named as a's output would be
    listing.write_text(f"{src}\n")
    r = main_cli("batch", "convert", "--from-list", str(listing), "-o", str(tmp_path / "in" / "{stem}.trc"),
                 "--force", "--manifest", str(tmp_path / mf.NAME), *FROM_UNITS, "--jobs", "1")
    assert r.returncode == 2, r.stderr
    line = _one_line(r.stderr)
    assert str(listing) in line and "--from-list" in line
    assert listing.read_text() == f"{src}\n"
    assert not (tmp_path / mf.NAME).exists()


def _asf_amc(folder: Path) -> tuple[Path, Path]:
    from tests.support.fuzz_targets import SMALL_AMC, SMALL_ASF

    folder.mkdir(parents=True, exist_ok=True)
    asf, amc = folder / "subject.asf", folder / "walk.amc"
    asf.write_bytes(SMALL_ASF)
    amc.write_bytes(SMALL_AMC)
    return asf, amc


def test_a_manifest_that_is_the_motion_file_of_an_asf_input_is_refused(tmp_path):
    asf, amc = _asf_amc(tmp_path / "in")
    before = _snapshot(tmp_path / "in")
    r = main_cli("batch", "convert", f"{asf}?motion={amc}", "-o", str(tmp_path / "out" / "{stem}.trc"),
                 "--manifest", str(amc), "--jobs", "1")
    assert r.returncode == 2, r.stderr
    assert "is an input of this run" in _one_line(r.stderr) and str(amc) in r.stderr.decode()
    assert _snapshot(tmp_path / "in") == before
    assert not (tmp_path / "out").exists()


def test_an_output_that_another_take_reads_beside_its_input_is_refused(tmp_path):
    asf, amc = _asf_amc(tmp_path / "d")
    bvh = bvh_takes(tmp_path / "d", ["walk.bvh"])[0]  # its output, d/walk.amc, is what the ASF take reads
    before = _snapshot(tmp_path / "d")
    # (--to trc: a TRC under any name) today both takes run, and the second replaces walk.amc
    r = main_cli("batch", "convert", f"{asf}?motion={amc}", str(bvh), "-o", str(tmp_path / "d" / "{stem}.amc"),
                 "--to", "trc", *FROM_UNITS, "--force", "--manifest", str(tmp_path / mf.NAME), "--jobs", "1")
    assert r.returncode == 2, r.stderr
    line = _one_line(r.stderr)
    assert "is an input of this run" in line and str(amc) in line and str(bvh) in line
    assert _snapshot(tmp_path / "d") == before


def test_a_manifest_that_is_a_fifo_a_device_or_a_folder_is_refused_without_blocking(tmp_path):
    src = bvh_takes(tmp_path / "in", ["a.bvh"])[0]
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    (tmp_path / "folder").mkdir()
    for manifest in (str(fifo), "/dev/zero", str(tmp_path / "folder")):
        # a subprocess, bounded: an open of a FIFO no one reads would block this test forever
        r = subprocess.run(mocapctl_argv("batch", "convert", str(src), "-o", str(tmp_path / "out" / "{stem}.trc"),
                                         "--manifest", manifest, *FROM_UNITS, "--jobs", "1"),
                           env=checkout_env(), capture_output=True, timeout=60)
        assert r.returncode == 2, (manifest, r.stderr)
        assert "is not a regular file" in _one_line(r.stderr) and manifest in r.stderr.decode()
        assert not (tmp_path / "out").exists()


def test_a_field_that_leads_out_of_the_folder_the_template_names_is_refused(tmp_path, monkeypatch):
    # '../in/*/../../*.bvh' finds ../a.bvh with {relpath} '../a': 'out/{relpath}.trc' would write
    # ./a.trc, outside out/; an input '../a.bvh' in 'out/{parent}/{stem}.trc' leaves out/ as well
    bvh_takes(tmp_path, ["a.bvh"])
    (tmp_path / "in" / "x").mkdir(parents=True)
    (tmp_path / "w").mkdir()
    monkeypatch.chdir(tmp_path / "w")
    for inputs, template in (("../in/*/../../*.bvh", "out/{relpath}.trc"), ("../a.bvh", "out/{parent}/{stem}.trc")):
        r = main_cli("batch", "convert", inputs, "-o", template, *FROM_UNITS, "--jobs", "1", "--force")
        assert r.returncode == 2, (template, r.stderr)
        assert "outside out" in _one_line(r.stderr), r.stderr
    assert list((tmp_path / "w").iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bvh", "in", "w"]


def test_the_encoders_log_folder_of_a_take_is_named_for_it_and_removed_with_its_temporaries(tmp_path, monkeypatch):
    # a render take stopped in a worker (over --take-timeout, kill -9) cannot clean up: its
    # ffmpeg log folder in $TMPDIR stayed behind, one per take, named like no take's
    import tempfile

    from mocapctl.files import remove_temporaries, tagged_temporaries
    from mocapctl.raster.writers import VideoWriter

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    with tagged_temporaries("f00dcafe-3"):
        writer = VideoWriter(str(tmp_path / "v.mp4"), 30, size=(64, 48))
    try:
        assert [p.name.startswith(".mocapctl-f00dcafe-3-") for p in tmp_path.iterdir()] == [True]
        assert remove_temporaries(str(tmp_path), "f00dcafe")  # what the run does at its end
        assert list(tmp_path.iterdir()) == []
    finally:
        writer.abort()


def test_a_from_list_file_is_read_as_names_and_bounded(tmp_path):
    src = bvh_takes(tmp_path / "in", ["a.bvh"])[0]
    odd = tmp_path / "in" / os.fsdecode(b"caf\xe9.bvh")  # a Latin-1 name: no UTF-8, yet a file
    odd.write_bytes(src.read_bytes())
    listing = tmp_path / "todo.txt"
    listing.write_bytes(os.fsencode(f"{src}\n") + os.fsencode(str(odd)) + b"\n")
    out = tmp_path / "out"
    r = main_cli("batch", "convert", "--from-list", str(listing), "-o", str(out / "{stem}.trc"), *FROM_UNITS,
                 "--jobs", "1")
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(os.fsencode(out))) == [b"a.trc", b"caf\xe9.trc", os.fsencode(mf.NAME)]
    # a list that never ends a line (/dev/zero; here 32 MiB of zeros), or one of garbage: exit 2 at
    # its first bad line, holding no more than a line's limit of it (it was read whole, and
    # /dev/zero until a MemoryError)
    zeros, garbage = tmp_path / "zeros.txt", tmp_path / "garbage.txt"
    with open(zeros, "wb") as fp:
        fp.truncate(32 << 20)
    garbage.write_bytes(b"\xff\xfe\x00zz\n" * 100_000)
    for name, what in ((str(zeros), "longer than"), (str(garbage), "no such file")):
        with memory.traced() as mem:
            r = main_cli("batch", "convert", "--from-list", name, "-o", str(tmp_path / "o2" / "{stem}.trc"),
                         *FROM_UNITS, "--jobs", "1")
        assert r.returncode == 2, (name, r.stderr)
        line = _one_line(r.stderr)
        assert what in line and f"{name}:1" in line, line
        assert mem.peak < 4 << 20, mem.peak


def test_a_manifest_that_cannot_be_written_is_one_line_naming_it(tmp_path):
    from tests.support.disks import small_disk

    src = bvh_takes(tmp_path / "in", ["a.bvh"])[0]
    with small_disk(tmp_path / "disk", "64k") as disk:
        fd = os.open(disk / "filler", os.O_WRONLY | os.O_CREAT)  # the disk full, to the last byte
        with contextlib.suppress(OSError):
            while True:
                os.write(fd, b"\0" * 512)
        os.close(fd)
        manifest = disk / mf.NAME
        r = main_cli("batch", "convert", str(src), "-o", str(tmp_path / "out" / "{stem}.trc"), *FROM_UNITS,
                     "--jobs", "1", "--manifest", str(manifest))
    assert r.returncode == 1, r.stderr
    line = _one_line(r.stderr)
    assert line == f"mocapctl: error: {manifest}: No space left on device\n", line


def test_a_manifest_that_is_the_folder_of_an_output_or_inside_one_is_refused_writing_nothing(tmp_path):
    # --manifest out for 'out/{stem}.trc': the manifest was made as a file 'out', then the run
    # failed to make its output folder ('File exists', exit 1), the stray file left behind
    src = bvh_takes(tmp_path / "in", ["a.bvh"])[0]
    for template, manifest in (("out/{stem}.trc", "out"), ("{stem}", "a/m.jsonl")):
        r = main_cli("batch", "convert", str(src), "-o", str(tmp_path / "w" / template), "--to", "trc", *FROM_UNITS,
                     "--jobs", "1", "--manifest", str(tmp_path / "w" / manifest))
        assert r.returncode == 2, (manifest, r.stderr)
        assert "--manifest" in _one_line(r.stderr), r.stderr
        assert not (tmp_path / "w").exists()
