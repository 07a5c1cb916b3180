"""The on-disk JSON records (stabtools.core.diskcache): atomic writes, best-effort reads, the size cap."""

from __future__ import annotations

import os

import pytest

import stabtools.core.diskcache as dc


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("STABTOOLS_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(dc, "_WRITES", {})
    return tmp_path


def test_a_record_round_trips_and_a_wrong_or_damaged_one_reads_as_none(cache):
    assert dc.write_record("laws", "abc", {"x": [1, 2.5]})
    assert dc.read_record("laws", "abc") == {"x": [1, 2.5], "key": "abc"}
    assert dc.read_record("laws", "missing") is None
    (cache / "laws" / "bad.json").write_text("{not json")
    assert dc.read_record("laws", "bad") is None
    (cache / "laws" / "other.json").write_text('{"key": "abc"}')  # a record under another key's name
    assert dc.read_record("laws", "other") is None
    assert not dc.write_record("laws", "nan", {"x": float("nan")})  # strict JSON: nothing written
    assert not (cache / "laws" / "nan.json").exists()
    assert not list((cache / "laws").glob("*.tmp"))


def test_prune_removes_the_oldest_records_past_the_cap(cache):
    for k in range(10):
        dc.write_record("programs", f"r{k}", {"k": k})
        os.utime(cache / "programs" / f"r{k}.json", ns=(10**9 * (k + 1),) * 2)  # r0 oldest
    assert dc.prune("programs", max_records=10) == 0  # at the cap: nothing to do
    assert dc.prune("programs", max_records=8) == 4  # down to 3/4 of the cap, oldest first
    left = sorted(p.stem for p in (cache / "programs").glob("*.json"))
    assert left == [f"r{k}" for k in range(4, 10)]


def test_writes_check_the_cap_every_prune_every_writes(cache, monkeypatch):
    monkeypatch.setattr(dc, "PRUNE_EVERY", 5)
    monkeypatch.setenv("STABTOOLS_CACHE_MAX_RECORDS", "4")
    for k in range(4):
        dc.write_record("laws", f"r{k}", {})
    assert len(list((cache / "laws").glob("*.json"))) == 4  # no check yet
    dc.write_record("laws", "r4", {})  # the 5th write checks: 5 > 4, keep 3
    assert len(list((cache / "laws").glob("*.json"))) == 3
