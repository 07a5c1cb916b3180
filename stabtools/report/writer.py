"""Writing a report to disk (:func:`write_report`) and the progress bar the builder shows (:func:`progress`).

:func:`write_report` writes ``DIR/report.md``, ``DIR/report.html``, ``DIR/figures/<name>.png``,
``DIR/data/<name>.csv`` and ``DIR/summary.json`` atomically:

* everything goes into a temporary directory beside ``DIR``, named ``.<DIR name>.stabtools-tmp-<pid>-<random>``
  (same parent, so the final rename stays on one file system), created with the normal permissions (the
  umask's default, not ``mkdtemp``'s 0700);
* ``DIR`` is replaced only when every file was written, by two renames (``DIR`` →
  ``.<DIR name>.stabtools-old-<pid>-<random>``, temporary → ``DIR``) during which SIGINT and SIGTERM are held
  back, so a half-written file never replaces a complete one and a previous report survives any failure;
* on any exception, KeyboardInterrupt included, the temporary directory is removed;
* after a SIGKILL (nothing can clean up), the next :func:`write_report` into the same ``DIR`` removes the
  leftovers whose process is gone, and if the kill fell between the two renames it puts the previous report
  back first.

Layer ``report``; may import :mod:`stabtools.report.blocks`, :mod:`stabtools.report.markdown`,
:mod:`stabtools.report.html`, :mod:`stabtools.report.data` and ``stabtools.core``.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import shutil
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from tqdm import tqdm

from stabtools.core.jsonio import dumps
from stabtools.report.blocks import ReportError
from stabtools.report.data import csv_text, render_summary
from stabtools.report.html import render_html
from stabtools.report.markdown import render_markdown

__all__ = ["FORMATS", "MARKER", "write_report", "clean_stale", "progress"]

#: Output formats :func:`write_report` knows.
FORMATS = ("md", "html")
#: File that marks a directory as a stabtools report (so it may be replaced).
MARKER = ".stabtools-report"
#: Infix of the temporary (``tmp``) and displaced (``old``) directories beside the output directory.
SCRATCH = ".stabtools-"
_SCRATCH = re.compile(r"^\.(?P<name>.+)\.stabtools-(?P<kind>tmp|old)-(?P<pid>\d+)-[0-9a-f]+$")


def _looks_like_report(path: Path) -> bool:
    return (path / MARKER).exists() or not any(path.iterdir())


def write_report(report, out_dir: str | Path, formats: Sequence[str] = FORMATS) -> Path:
    """Write the report into ``out_dir`` atomically; return the directory.

    Parameters
    ----------
    report : Report
    out_dir : str or Path
        The output directory; an existing non-empty one is replaced only if it holds a previous stabtools
        report (the ``.stabtools-report`` marker).
    formats : sequence of {"md", "html"}
        Documents to write besides the figures, CSVs and ``summary.json``.

    Returns
    -------
    Path
        ``out_dir`` as an absolute path.

    Raises
    ------
    ReportError
        Unknown format, ``out_dir`` is a file or a non-report directory, or a block cannot be rendered.

    Notes
    -----
    See the module docstring: temporary directory beside ``out_dir``, removed on any exception; leftovers of a
    killed run are cleaned by the next run into the same directory.
    """
    formats = tuple(formats)
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise ReportError(f"unknown report format '{bad[0]}'; choose from {', '.join(FORMATS)}")
    out = Path(out_dir).absolute()
    parent = out.parent
    if parent.is_dir():
        clean_stale(out)
    if out.exists():
        if not out.is_dir():
            raise ReportError(f"cannot write the report to {out}: it exists and is not a directory")
        if not _looks_like_report(out):
            raise ReportError(
                f"refusing to replace {out}: it is not empty and holds no stabtools report (no {MARKER} file)"
            )
    parent.mkdir(parents=True, exist_ok=True)
    tmp, old = None, _scratch_name(out, "old")
    try:
        tmp = _scratch_dir(out, "tmp")
        _write_files(report, tmp, formats)
        _swap(tmp, out, old)
    finally:
        for path in (tmp, old):
            if path is not None and os.path.lexists(path):
                shutil.rmtree(path, ignore_errors=True)
    return out


def _scratch_name(out: Path, kind: str) -> Path:
    return out.parent / f".{out.name}{SCRATCH}{kind}-{os.getpid()}-{secrets.token_hex(4)}"


def _scratch_dir(out: Path, kind: str) -> Path:
    """A new, empty directory beside ``out`` with the umask's default permissions."""
    while True:
        path = _scratch_name(out, kind)
        try:
            os.mkdir(path)
        except FileExistsError:
            continue
        return path


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True
    return True


def clean_stale(out: str | Path) -> list[Path]:
    """Remove the leftovers of killed :func:`write_report` runs into ``out`` (their process is gone).

    Parameters
    ----------
    out : str or Path
        The output directory whose ``.<name>.stabtools-tmp-<pid>-*`` / ``-old-<pid>-*`` siblings are checked.

    Returns
    -------
    list of Path
        The directories removed.  When ``out`` is missing and a stale ``old`` directory holds a report (the
        run was killed between its two renames), that report is renamed back to ``out`` instead.
    """
    out = Path(out).absolute()
    removed = []
    try:
        entries = sorted(out.parent.iterdir())
    except OSError:
        return removed
    stale = []
    for entry in entries:
        m = _SCRATCH.match(entry.name)
        if m and m["name"] == out.name and entry.is_dir() and not entry.is_symlink():
            if not _pid_alive(int(m["pid"])):
                stale.append((m["kind"], entry))
    for kind, entry in stale:
        if kind == "old" and not os.path.lexists(out) and (entry / MARKER).exists():
            with contextlib.suppress(OSError):
                os.rename(entry, out)
                continue
        shutil.rmtree(entry, ignore_errors=True)
        removed.append(entry)
    return removed


def _write_files(report, root: Path, formats: tuple[str, ...]) -> None:
    (root / MARKER).write_text("stabtools report\n", encoding="utf-8")
    figures = report.figures()
    if figures:
        (root / "figures").mkdir()
        for fig in figures:
            (root / "figures" / f"{fig.name}.png").write_bytes(fig.png())
    tables = report.tables()
    files = dict(getattr(report, "data_files", None) or {})
    if tables or files:
        (root / "data").mkdir()
        for t in tables:
            (root / "data" / f"{t.name}.csv").write_text(csv_text(t), encoding="utf-8")
        for name, text in files.items():
            _check_data_name(name)
            (root / "data" / name).write_text(text, encoding="utf-8")
    summary = dumps(render_summary(report), indent=2, ensure_ascii=False)
    (root / "summary.json").write_text(summary + "\n", encoding="utf-8")
    timings = getattr(report, "timings", None)
    if timings:
        (root / "timings.json").write_text(dumps(timings, indent=2) + "\n", encoding="utf-8")
    if "md" in formats:
        (root / "report.md").write_text(render_markdown(report), encoding="utf-8")
    if "html" in formats:
        (root / "report.html").write_text(render_html(report), encoding="utf-8")


def _check_data_name(name: str) -> None:
    """A data file name is a plain file name (no directory, not hidden)."""
    if not isinstance(name, str) or not name or "/" in name or "\\" in name or name.startswith("."):
        raise ReportError(f"data file name {name!r} must be a plain file name")


@contextlib.contextmanager
def _signals_held():
    """Hold SIGINT and SIGTERM back (main thread only) and deliver them when the block ends."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    names = [s for s in ("SIGINT", "SIGTERM") if hasattr(signal, s)]
    previous = {}
    try:
        for name in names:
            sig = getattr(signal, name)
            previous[sig] = signal.signal(sig, lambda signum, frame: received.append(signum))
        yield
    finally:
        for sig, handler in previous.items():
            if handler is not None:
                signal.signal(sig, handler)
        for sig in dict.fromkeys(received):
            signal.raise_signal(sig)


def _swap(tmp: Path, out: Path, old: Path) -> None:
    """Put ``tmp`` at ``out``; a previous report at ``out`` is moved to ``old`` (for the caller to remove)."""
    with _signals_held():
        if not out.exists():
            os.rename(tmp, out)
            return
        os.rename(out, old)
        try:
            os.rename(tmp, out)
        except BaseException:
            os.rename(old, out)
            raise


# -- progress ------------------------------------------------------------------------------------------------


def progress(
    iterable=None,
    *,
    total: int | None = None,
    desc: str | None = None,
    quiet: bool = False,
    file=None,
    **kwargs,
):
    """A tqdm progress bar on stderr; disabled with ``quiet`` or when the stream is not a TTY.

    Works as an iterable wrapper (``for x in progress(xs, desc="FD")``) and as a context manager with
    ``.update(n)``.

    Parameters
    ----------
    iterable : iterable, optional
        Items to wrap.
    total : int, optional
        Expected number of items.
    desc : str, optional
        Label of the bar.
    quiet : bool, default False
        Disable the bar.
    file : file-like, optional
        Stream (default ``sys.stderr``).
    **kwargs
        Further ``tqdm`` options.

    Returns
    -------
    tqdm.tqdm
    """
    stream = sys.stderr if file is None else file
    try:
        tty = bool(stream.isatty())
    except (AttributeError, ValueError):
        tty = False
    return tqdm(
        iterable,
        total=total,
        desc=desc,
        file=stream,
        disable=quiet or not tty,
        leave=False,
        dynamic_ncols=True,
        **kwargs,
    )
