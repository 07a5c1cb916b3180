"""Spec-loader fuzz cases: mutated and byte-corrupted copies of the shipped specs, written back as TOML.

Used by the reliability bench (:mod:`stabtools.bench.reliability`, targets ``spec`` and ``report-spec``) and
by ``tests/test_fuzz_spec.py``; generation only (running and judging a case stays in the bench).
"""

from __future__ import annotations

import math
import random

__all__ = ["SHIPPED_SPECS", "generate_spec", "shipped_spec_texts", "to_toml"]


#: The shipped specs the spec generator mutates (``stabtools/data/<name>.toml``).
SHIPPED_SPECS = ("paper", "calibration", "custom_acc")
_ODD_VALUES = [0, -1, 1, 2, 3, -1e9, 1e9, 10**12, 2**63, -(2**63), 1e308, -1e308, 5e-324, 0.5, -0.0,
               math.nan, math.inf, -math.inf, True, False, "", "x", "ring", "idm", "ovrv", "type1", "paper",
               "nan", "1e999", "\x00", "é" * 3, "a" * 300, [], [1], [1, 2], [math.nan, 1.0], [-1.0, -2.0],
               [[1]], ["a"], [True], {}, {"a": 1}, {"start": 0, "stop": 1e9, "step": 1e-9},
               {"start": 0, "stop": 1, "num": 10**9}, {"start": 1, "stop": 0, "step": 1}]
_ODD_KEYS = ["x", "", " ", "name", "class", "params", "model", "expression", "size", "sizes", "attacks",
             "delta", "delta1", "vehicles", "é", "a.b", "0", "__class__"]


def shipped_spec_texts() -> dict[str, str]:
    """The text of each shipped spec, by name (:data:`SHIPPED_SPECS`).

    Returns
    -------
    dict of str to str
    """
    import importlib.resources

    root = importlib.resources.files("stabtools") / "data"
    return {name: (root / f"{name}.toml").read_text(encoding="utf-8") for name in SHIPPED_SPECS}


def _toml_key(key: str) -> str:
    if key and all(c.isascii() and (c.isalnum() or c in "-_") for c in key):
        return key
    return _toml_string(key)


def _toml_string(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped, everything else literal."""
    out = []
    for c in text:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'



def _toml_value(value, depth: int = 0) -> str:
    if depth > 200:
        raise ValueError("too deep to write")
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v, depth + 1) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v, depth + 1)}" for k, v in value.items()) + "}"
    raise TypeError(type(value).__name__)


def to_toml(data: dict) -> str:
    """TOML text of a parsed spec: one ``key = value`` line per top-level key (inline tables and arrays).

    Parameters
    ----------
    data : dict
        A table as :mod:`tomllib` returns it (int, float incl. NaN/inf, bool, str, list, dict).

    Returns
    -------
    str
        Text that :func:`tomllib.loads` reads back to an equal table (NaN compares unequal).
    """
    return "".join(f"{_toml_key(k)} = {_toml_value(v)}\n" for k, v in data.items())


def _leaves(data, path=()):
    """Every (path, value) of a parsed table, tables and arrays included."""
    yield path, data
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _leaves(v, (*path, i))


def _set(data, path, value):
    node = data
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value


def _delete(data, path):
    node = data
    for k in path[:-1]:
        node = node[k]
    del node[path[-1]]


def _odd_value(rng: random.Random, old):
    roll = rng.random()
    if roll < 0.15 and isinstance(old, int | float) and not isinstance(old, bool):
        return rng.choice([old * 10**rng.randrange(1, 12), -old, old + 1, old - 1, 0, old * 1e-9])
    if roll < 0.22:  # deep nesting of arrays / inline tables
        depth = rng.choice([5, 15, 17, 40, 400])
        value = rng.choice([1, "x", {}])
        for _ in range(depth):
            value = [value] if rng.random() < 0.5 else {"a": value}
        return value
    return rng.choice(_ODD_VALUES)


def generate_spec(rng: random.Random, texts: dict[str, str] | None = None) -> tuple[str, str]:
    """A mutated copy of a shipped spec (seeded by ``rng``), and what was done to it.

    Mutations: a value replaced by one of another type, NaN/inf, a huge, negative or scaled number, or a deep
    nest; a key deleted or an unknown one added; many attacks; or the text itself byte-corrupted (flipped,
    inserted, deleted or truncated characters).

    Parameters
    ----------
    rng : random.Random
        Seeded generator.
    texts : dict, optional
        Spec texts by name (default :func:`shipped_spec_texts`).

    Returns
    -------
    text : str
        TOML text (possibly invalid).
    what : str
        The mutation, e.g. ``"set ring.vehicles = -1"``.
    """
    import tomllib

    texts = texts or _spec_texts()
    name = rng.choice(sorted(texts))
    text = texts[name]
    roll = rng.random()
    if roll < 0.25:
        chars = list(text)
        for _ in range(rng.choice([1, 1, 2, 5, 20])):
            i = rng.randrange(len(chars))
            op = rng.randrange(4)
            ch = rng.choice(["=", "[", "]", "{", "}", '"', "'", ",", "\n", "#", ".", "-", "0", "9", "e", " ",
                             "\x00", "\x7f", "\ufffd", "é", chr(rng.randrange(32, 127))])
            if op == 0:
                chars[i] = ch
            elif op == 1:
                chars.insert(i, ch)
            elif op == 2:
                del chars[i]
            else:
                chars = chars[:i]
                break
        return "".join(chars), f"{name}: corrupted text"
    data = tomllib.loads(text)
    if roll < 0.3:
        n = rng.choice([0, 50, 1001, 5000])
        first = data.get("attacks", [{}])[0] if data.get("attacks") else {}
        data["attacks"] = [dict(first, name=f"a{i}") for i in range(n)]
        return to_toml(data), f"{name}: {n} attacks"
    items = [(p, v) for p, v in _leaves(data) if p]
    path, old = rng.choice(items)
    shown = ".".join(str(k) for k in path)
    if roll < 0.42:
        _delete(data, path)
        what = f"deleted {shown}"
    elif roll < 0.52 and isinstance(old, dict):
        key = rng.choice(_ODD_KEYS)
        old[key] = _odd_value(rng, None)
        what = f"added {shown}.{key}"
    else:
        value = _odd_value(rng, old)
        _set(data, path, value)
        what = f"set {shown} = {str(value)[:40]}"
    try:
        return to_toml(data), f"{name}: {what}"
    except ValueError:
        return text, f"{name}: unchanged"


_TEXTS: dict[str, str] = {}


def _spec_texts() -> dict[str, str]:
    if not _TEXTS:
        _TEXTS.update(shipped_spec_texts())
    return _TEXTS
