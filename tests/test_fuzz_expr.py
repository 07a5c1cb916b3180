"""Fuzzing the safe parser: grammar-valid, mutated and arbitrary strings; nothing ever executes.

Bounded by default (derandomized, a few hundred examples, a few seconds); set ``STABTOOLS_FUZZ_EXAMPLES`` for more.
"""

from __future__ import annotations

import os
import random
import time

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stabtools.bench import reliability
from stabtools.bench.reliability import SENTINEL, check_parser_case, generate_expression

N = int(os.environ.get("STABTOOLS_FUZZ_EXAMPLES", "0"))
FUZZ = settings(max_examples=N or 300, derandomize=True, deadline=None, database=None,
                suppress_health_check=list(HealthCheck))
#: Per-case time limit [s] (generous: the parser itself answers in milliseconds).
CASE_SECONDS = 5.0


def _check(text: str) -> None:
    t0 = time.perf_counter()
    failure = check_parser_case(text)
    elapsed = time.perf_counter() - t0
    assert failure is None, f"{text!r}: {failure}"
    assert elapsed < CASE_SECONDS, f"{text!r} took {elapsed:.1f} s"
    assert not SENTINEL, f"{text!r} executed code"


@FUZZ
@given(st.integers(min_value=0, max_value=2**32))
def test_generated_and_mutated_expressions(seed):
    _check(generate_expression(random.Random(seed)))


@settings(FUZZ, max_examples=N or 150)
@given(st.text(max_size=200))
def test_arbitrary_text(text):
    _check(text)


@settings(FUZZ, max_examples=N or 100)
@given(st.text(alphabet="s v dv k1 ( ) + - * / ** , . 0 1 e exp log sqrt tanh min max [ ] ' _", max_size=120))
def test_expression_alphabet(text):
    _check(text)


def test_payloads_execute_nothing():
    payload = reliability._SENTINEL_CODE
    for text in (payload, f"exp({payload})", f"s + {payload}", f"({payload}) ** 2",
                 f"[{payload} for s in (1,)]", f"(lambda: {payload})()"):
        _check(text)
    assert SENTINEL == []


def test_bench_findings_are_parse_errors():
    """Cases the 10,000-case reliability bench found escaping as ValueError/ZeroDivisionError (issue 10):
    sympy refuses ``max``/``min`` of an undefined (``zoo``) or non-real argument, and ``exp(1e308/0.0)``
    divides by zero while folding the constant; ``1if s else 0`` warned on stderr before its error."""
    import warnings

    for text in ("log(min(-1 * -(0.0) ** -(k1), sqrt(k2)))", "-(v / exp(1e308 / 0.0)) - 100",
                 "max(k1, log(-(exp(dv + dv))))", "sin(max(100 / 0, -(k1 * 2.5), ((s)) * -(1e308)))"):
        _check(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _check("1if s else 0")
