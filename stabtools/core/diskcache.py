"""The on-disk cache directory and atomic JSON records in it (compiled kernels, law artefacts).

A record is a JSON file named by a hash key, written to a temporary file in the same directory and moved into
place, so concurrent writers are safe and a reader never sees half a file.  Reading is best effort: a missing,
unreadable or malformed record is ``None`` (the caller rebuilds it), never an error.

May import: nothing of stabtools.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import os
import pathlib
import tempfile

__all__ = ["cache_dir", "atomic_write", "read_record", "write_record", "source_hash", "prune", "MAX_RECORDS",
           "PRUNE_EVERY"]

#: Records kept per store (``$STABTOOLS_CACHE_MAX_RECORDS`` overrides): a sweep of many separate calls with
#: distinct parameter values writes one small record per value, so the oldest are removed past this count.
MAX_RECORDS = 20_000
#: A process checks a store's size after every this many of its writes to it.
PRUNE_EVERY = 200
_WRITES: dict[str, int] = {}


def cache_dir() -> pathlib.Path:
    """Directory of the on-disk caches (generated kernels, law artefacts).

    Returns
    -------
    pathlib.Path
        ``$STABTOOLS_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/stabtools`` or ``~/.cache/stabtools``.
    """
    env = os.environ.get("STABTOOLS_CACHE_DIR")
    if env:
        return pathlib.Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "stabtools"


@functools.lru_cache(maxsize=16)
def source_hash(files: tuple[str, ...], packages: tuple[str, ...] = ()) -> str:
    """A hash of the package files ``files`` (paths relative to the ``stabtools`` package) and of the
    installed versions of ``packages`` (read from their ``release.py`` or ``version.py`` without importing them):
    part of a cache key, so a record made by other code is never read.

    Parameters
    ----------
    files : tuple of str
        E.g. ``("models/expr.py",)``.
    packages : tuple of str
        Import names of third-party packages whose version matters (e.g. ``("sympy",)``).

    Returns
    -------
    str
        Hex digest (memoised per process).
    """
    root = pathlib.Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for rel in files:
        h.update(rel.encode() + b"\0")
        h.update((root / rel).read_bytes())
    for name in packages:
        spec = importlib.util.find_spec(name)
        here = pathlib.Path(spec.origin).parent if spec is not None and spec.origin else None
        found = b"?"
        for version_file in ("release.py", "version.py", "_version.py"):
            if here is not None and (here / version_file).is_file():
                found = (here / version_file).read_bytes()
                break
        h.update(name.encode() + b"\0" + found)
    return h.hexdigest()


def atomic_write(path: pathlib.Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same directory moved into place: a reader sees
    the old file or the whole new one, and concurrent writers are safe (the directory is created if missing).

    Parameters
    ----------
    path : pathlib.Path
        Destination.
    data : bytes
        Content.

    Returns
    -------
    None

    Raises
    ------
    OSError
        If the directory or the file cannot be written (the temporary file is removed).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _path(store: str, key: str) -> pathlib.Path:
    return cache_dir() / store / f"{key}.json"


def read_record(store: str, key: str) -> dict | None:
    """The JSON record ``key`` of the cache ``store``, or ``None`` if absent or unreadable.

    Parameters
    ----------
    store : str
        Sub-directory of :func:`cache_dir` (e.g. ``"laws"``).
    key : str
        File stem (a hash).

    Returns
    -------
    dict or None
        The record; ``None`` when the file is missing, unreadable, not JSON, not an object, or holds another
        key (``record["key"] != key``).
    """
    try:
        with open(_path(store, key), encoding="utf-8") as fh:
            record = json.load(fh)
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("key") != key:
        return None
    return record


def write_record(store: str, key: str, record: dict) -> bool:
    """Write ``record`` (with ``record["key"] = key``) atomically; failures (read-only disk, ...) are ignored.

    Parameters
    ----------
    store : str
        Sub-directory of :func:`cache_dir`.
    key : str
        File stem (a hash).
    record : dict
        JSON-serialisable content (finite floats only).

    Returns
    -------
    bool
        Whether the record was written.
    """
    try:
        text = json.dumps({**record, "key": key}, allow_nan=False, separators=(",", ":"))
        atomic_write(_path(store, key), text.encode("utf-8"))
    except (OSError, ValueError, TypeError):
        return False
    n = _WRITES[store] = _WRITES.get(store, 0) + 1
    if n % PRUNE_EVERY == 0:
        prune(store)
    return True


def prune(store: str, max_records: int | None = None) -> int:
    """Remove the oldest records (by modification time) of ``store`` once it holds more than ``max_records``,
    down to three quarters of that; best effort (a record another process removes first is skipped).

    Parameters
    ----------
    store : str
        Sub-directory of :func:`cache_dir`.
    max_records : int, optional
        The cap (default ``$STABTOOLS_CACHE_MAX_RECORDS``, else :data:`MAX_RECORDS`).

    Returns
    -------
    int
        Records removed.
    """
    if max_records is None:
        try:
            max_records = int(os.environ.get("STABTOOLS_CACHE_MAX_RECORDS", MAX_RECORDS))
        except ValueError:
            max_records = MAX_RECORDS
    root = cache_dir() / store
    try:
        entries = [e for e in os.scandir(root) if e.name.endswith(".json")]
    except OSError:
        return 0
    if len(entries) <= max(0, max_records):
        return 0
    dated = []
    for e in entries:
        try:
            dated.append((e.stat().st_mtime_ns, e.path))
        except OSError:
            continue
    dated.sort()
    removed = 0
    for _, path in dated[: len(dated) - (3 * max(0, max_records)) // 4]:
        try:
            os.unlink(path)
            removed += 1
        except OSError:
            continue
    return removed
