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

__all__ = ["cache_dir", "read_record", "write_record", "source_hash"]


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
    path = _path(store, key)
    try:
        text = json.dumps({**record, "key": key}, allow_nan=False, separators=(",", ":"))
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
    except (OSError, ValueError, TypeError):
        return False
    return True
