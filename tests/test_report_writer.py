"""The atomic report writer (stabtools.report.writer): interrupted, killed and concurrent runs, permissions."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from stabtools.report import Report, Section, Table, Text, write_report, writer
from stabtools.report.writer import MARKER, clean_stale


def _report(title: str = "r", rows: int = 3) -> Report:
    table = Table("t", ("i", "x"), [(i, i / 7) for i in range(rows)], "a table")
    return Report(title, (Section("s", (Text("hello"), table)),), {"n": rows})


def _snapshot(out: Path) -> dict:
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in out.rglob("*") if p.is_file()}


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_output_directory_gets_normal_permissions(tmp_path):
    out = write_report(_report(), tmp_path / "rep")
    assert out.stat().st_mode & 0o777 == 0o777 & ~_umask()
    # replacing keeps normal permissions too
    out = write_report(_report("again"), out)
    assert out.stat().st_mode & 0o777 == 0o777 & ~_umask()


@pytest.mark.parametrize("exc", [RuntimeError("disk on fire"), KeyboardInterrupt()])
def test_exception_midway_keeps_previous_report_and_leaves_no_temp_dir(tmp_path, monkeypatch, exc):
    out = write_report(_report("old"), tmp_path / "rep")
    before = _snapshot(out)
    seen = []

    def boom(report):
        seen.extend(p.name for p in tmp_path.iterdir())
        raise exc

    # report.md is written after the CSVs and summary.json: the temporary directory is half full.
    monkeypatch.setattr(writer, "render_markdown", boom)
    with pytest.raises(type(exc)):
        write_report(_report("new"), out)
    assert any(".rep.stabtools-tmp-" in name for name in seen)  # it was named recognisably
    assert _snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]


@pytest.fixture
def default_sigint():
    # Python's own SIGINT handler is what raises KeyboardInterrupt, but a process started with SIGINT ignored
    # (a background job of a non-interactive shell, nohup) keeps SIG_IGN, and the test then failed unless an
    # earlier test on the same worker (the notebook client) had happened to install the default handler.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_interrupt_during_the_swap_is_delivered_after_it(tmp_path, monkeypatch, default_sigint):
    out = write_report(_report("old"), tmp_path / "rep")
    real_rename = os.rename
    calls = []

    def rename(src, dst):
        calls.append((Path(src).name, Path(dst).name))
        real_rename(src, dst)
        if len(calls) == 1:  # between "out → old" and "tmp → out"
            signal.raise_signal(signal.SIGINT)

    monkeypatch.setattr(writer.os, "rename", rename)
    with pytest.raises(KeyboardInterrupt):
        write_report(_report("new"), out)
    assert len(calls) == 2  # the second rename ran before the interrupt was delivered
    assert "# new" in (out / "report.md").read_text(encoding="utf-8")
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]


_CHILD = textwrap.dedent(
    """
    import sys, time
    from stabtools.report import Report, Section, Table, Text, write_report
    from stabtools.report import blocks

    real = blocks.Table.formatted
    def slow(self):
        time.sleep(0.05)
        return real(self)
    blocks.Table.formatted = slow
    # 100 tables: their CSVs and summary.json are written first (~0.6 CPU-s), then rendering sleeps 5 s in all
    # before report.md, the window in which the parent (polling every 20 ms) kills this process
    tables = tuple(Table(f"t{k}", ("i", "x"), [(i, i / 7) for i in range(200)]) for k in range(100))
    write_report(Report("killed", (Section("s", (Text("big"),) + tables),)), sys.argv[1])
    """
)


def test_sigkill_keeps_previous_report_and_next_run_removes_stale_temp_dir(tmp_path):
    out = write_report(_report("old"), tmp_path / "rep")
    before = _snapshot(out)
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(out)])
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            tmps = [p for p in tmp_path.iterdir() if ".rep.stabtools-tmp-" in p.name]
            if tmps and (tmps[0] / "summary.json").exists():  # mid-way: CSVs and summary written, no report.md
                break
            assert child.poll() is None, "the child finished before it could be killed"
            time.sleep(0.02)
        else:
            pytest.fail("the child never started writing")
        child.send_signal(signal.SIGKILL)
    finally:
        child.wait(timeout=30)
    assert child.returncode == -signal.SIGKILL
    assert tmps[0].name.startswith(f".rep.stabtools-tmp-{child.pid}-")
    assert _snapshot(out) == before  # the previous report is intact
    assert tmps[0].exists()  # nothing could clean up after SIGKILL ...
    write_report(_report("next"), out)  # ... the next run does
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]
    assert "# next" in (out / "report.md").read_text(encoding="utf-8")


def test_stale_displaced_report_is_put_back_when_the_kill_fell_between_the_renames(tmp_path):
    out = write_report(_report("old"), tmp_path / "rep")
    before = _snapshot(out)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    os.rename(out, tmp_path / f".rep.stabtools-old-{pid}-deadbeef")
    (tmp_path / f".rep.stabtools-tmp-{pid}-cafe0123").mkdir()
    (tmp_path / f".other.stabtools-tmp-{pid}-cafe0123").mkdir()  # another directory's leftovers: not ours
    clean_stale(out)
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [f".other.stabtools-tmp-{pid}-cafe0123", "rep"]


def test_live_process_temp_dirs_are_left_alone(tmp_path):
    out = tmp_path / "rep"
    live = tmp_path / f".rep.stabtools-tmp-{os.getppid()}-0123abcd"
    live.mkdir()
    assert clean_stale(out) == []
    assert live.exists()


def test_concurrent_reports_into_different_directories_do_not_interfere(tmp_path):
    outs = [tmp_path / "a", tmp_path / "b", tmp_path / "a.b"]
    errors = []

    def run(out, k):
        try:
            for i in range(5):
                write_report(_report(f"{out.name} {i}", rows=50 + k), out)
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(o, k)) for k, o in enumerate(outs)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "a.b", "b"]
    for k, out in enumerate(outs):
        assert (out / MARKER).exists()
        assert f"# {out.name} 4" in (out / "report.md").read_text(encoding="utf-8")
        assert (out / "data" / "t.csv").read_text(encoding="utf-8").count("\n") == 51 + k


def test_concurrent_processes_into_different_directories(tmp_path):
    code = "import sys; from stabtools.report import Report, Section, Text, write_report; " \
           "[write_report(Report(sys.argv[1], (Section('s', (Text('x'),)),)), sys.argv[2]) for _ in range(3)]"
    procs = [subprocess.Popen([sys.executable, "-c", code, name, str(tmp_path / name)]) for name in ("p", "q")]
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p", "q"]
    for name in ("p", "q"):
        assert f"# {name}" in (tmp_path / name / "report.md").read_text(encoding="utf-8")
