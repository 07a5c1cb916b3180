"""Fuzzing the spec loader: ``load_spec`` returns a Scenario or raises one SpecError line naming the field.

Inputs: the shipped specs (``stabtools/data/*.toml``) with a value replaced by one of another type, NaN/inf, a huge,
negative or scaled number or a deep nest; keys deleted or unknown keys added; thousands of attacks; and
byte-corrupted copies of their text (:func:`stabtools.bench.reliability.generate_spec`, shared with
``stabtools bench --only reliability``).  Bounded to about 30 s by default (derandomized); set
``STABTOOLS_FUZZ_EXAMPLES`` for more.
"""

from __future__ import annotations

import math
import os
import random
import tomllib
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stabtools.bench.reliability import check_spec_case, generate_spec, shipped_spec_texts, to_toml
from stabtools.core.errors import SpecError
from stabtools.report.spec import Scenario, load_spec

N = int(os.environ.get("STABTOOLS_FUZZ_EXAMPLES", "0"))
FUZZ = settings(max_examples=N or 20, derandomize=True, deadline=None, database=None,
                suppress_health_check=list(HealthCheck))
TEXTS = shipped_spec_texts()


def _path(keys) -> str:
    """The loader's key-path format: ``attacks[1].bounds.delta``."""
    out = ""
    for k in keys:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else str(k))
    return out


def _leaves(data, keys=()):
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _leaves(v, (*keys, k))
    elif isinstance(data, list) and data and isinstance(data[0], dict):
        for i, v in enumerate(data):
            yield from _leaves(v, (*keys, i))
    else:
        yield keys, data


def _load(text: str):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_spec(text)


def test_toml_writer_round_trips_the_shipped_specs():
    """The generator's TOML writer reproduces each shipped spec exactly (so mutations are what they say)."""
    for name, text in TEXTS.items():
        data = tomllib.loads(text)
        assert tomllib.loads(to_toml(data)) == data, name


@FUZZ
@given(st.integers(min_value=0, max_value=2**32))
def test_mutated_and_corrupted_shipped_specs(seed):
    text, what = generate_spec(random.Random(seed))
    failure = check_spec_case(text)
    assert failure is None, f"{what}: {failure}"


_SCALARS = st.one_of(
    st.integers(min_value=-(2**64), max_value=2**64),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=30),
    st.booleans(),
    st.lists(st.one_of(st.floats(allow_nan=True), st.text(max_size=3)), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
)


@settings(FUZZ, max_examples=N or 20)
@given(st.sampled_from(sorted(TEXTS)), st.integers(min_value=0), _SCALARS)
def test_a_value_of_another_type_is_named(name, index, value):
    """Replacing one scalar of a shipped spec by a value of another type: a Scenario or an error at that key.

    When the loader refuses the spec, the message starts with a key path that is the replaced key itself or
    one of its parents (a range table or array is reported where it is read) — never another field.
    """
    data = tomllib.loads(TEXTS[name])
    leaves = list(_leaves(data))
    keys, old = leaves[index % len(leaves)]
    if type(old) is type(value) or (isinstance(old, float) and isinstance(value, int) and
                                    not isinstance(value, bool)):
        return  # same type: another test's concern (the physical checks may then name another field)
    node = data
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value
    try:
        out = _load(to_toml(data))
    except SpecError as exc:
        msg = str(exc)
        assert "\n" not in msg
        head = msg.split(": ")[0]
        where = _path(keys)
        # a [sizes.*] overlay is reported at its own path; the base key under it at the base path
        assert where.startswith(head) or head.startswith(where) or head.endswith(where.split(".", 2)[-1]) \
            or where.startswith("sizes.") or head.startswith("sizes."), f"{where} = {value!r}: {msg}"
    else:
        assert isinstance(out, Scenario)


@pytest.mark.parametrize("value, message", [
    (math.nan, "must be finite. Got nan"), (math.inf, "must be finite"), (-math.inf, "must be finite"),
    (-1.0, "must be >"), (1e308, "ring"), (True, "must be a number"), ("x", "must be a number"),
])
def test_ring_length_values(value, message):
    """NaN, ±inf, a negative, an absurd and a wrongly typed ring length: one line naming ``ring.length``."""
    data = tomllib.loads(TEXTS["paper"])
    data["ring"]["length"] = value
    with pytest.raises(SpecError) as info:
        _load(to_toml(data))
    msg = str(info.value)
    assert msg.startswith("ring") and message in msg and "\n" not in msg


def test_deep_nesting_is_refused_before_parsing():
    """5,000 nested arrays: refused by the depth limit (no RecursionError), naming the limit."""
    with pytest.raises(SpecError, match="nest"):
        _load("a = " + "[" * 5000 + "]" * 5000 + "\n")


def test_missing_and_extra_keys():
    data = tomllib.loads(TEXTS["paper"])
    del data["ring"]["vehicles"]
    data["ring"]["vehicle"] = 40
    with pytest.raises(SpecError, match=r"^ring\.vehicle: unknown key; expected one of"):
        _load(to_toml(data))
    data["ring"].pop("vehicle")
    out = _load(to_toml(data))  # ring.vehicles has a default
    assert isinstance(out, Scenario)


def test_many_attacks_are_refused_by_the_limit():
    data = tomllib.loads(TEXTS["paper"])
    data["attacks"] = [dict(data["attacks"][0], name=f"a{i}") for i in range(5000)]
    with pytest.raises(SpecError, match="attacks"):
        _load(to_toml(data))


@pytest.mark.parametrize("name", sorted(TEXTS))
def test_every_single_byte_truncation_point_sample(name):
    """Truncations of each shipped spec at 15 evenly spaced points: a Scenario or one SpecError line."""
    text = TEXTS[name]
    for cut in range(0, len(text), max(1, len(text) // 15)):
        failure = check_spec_case(text[:cut] + "\n")
        assert failure is None, f"{name} cut at {cut}: {failure}"


@pytest.mark.parametrize("where, value, message", [
    # found by the reliability bench (seed 1): both expanded in Python loops for minutes before any check
    (("ring", "vehicles"), 3_000_000_000_000, r"^ring\.vehicles: must be <= 100000 \(the max_vehicles limit\)"),
    (("attacks", 0, "delta"), {"start": 0, "stop": 1, "num": 100_000_000},
     r"^attacks\[0\]\.delta: expands to 100000000 values; at most 100000$"),
    # found by the reliability bench (seed 0): (stop - start) / step overflowed to inf (OverflowError in floor)
    (("attacks", 0, "delta"), {"start": 0.0, "stop": 1e308, "step": 0.02},
     r"^attacks\[0\]\.delta: expands to more than 1e308 values"),
    (("attacks", 0, "delta"), {"start": -1e308, "stop": 1e308, "step": 1.0},
     r"^attacks\[0\]\.delta: expands to more than 1e308 values"),
])
def test_huge_sizes_are_refused_before_expansion(where, value, message):
    import time

    data = tomllib.loads(TEXTS["custom_acc"])
    node = data
    for k in where[:-1]:
        node = node[k]
    node[where[-1]] = value
    t0 = time.process_time()
    with pytest.raises(SpecError, match=message):
        _load(to_toml(data))
    assert time.process_time() - t0 < 5.0  # CPU seconds: refused, not expanded


@pytest.mark.parametrize("value", [-0.0, 1, "x", {"a": 1}])
def test_attacks_of_another_type_under_a_size_overlay(value):
    """Found by the reliability bench (report-spec, seed 1): ``attacks = -0.0`` in a spec whose ``[sizes.reduced]``
    patches attacks by name was an internal TypeError in the overlay; it is the same SpecError as without it."""
    data = tomllib.loads(TEXTS["calibration"])
    assert isinstance(data["sizes"]["reduced"].get("attacks"), dict)  # the overlay patches attacks by name
    data["attacks"] = value
    with pytest.raises(SpecError, match=r"^attacks: must be an array of tables \(\[\[attacks\]\]\)"):
        load_spec(to_toml(data), size="reduced")
