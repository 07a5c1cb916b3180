"""Seeded normal draws of many rings at once, the same numbers as ``numpy.random.default_rng([seed, 0])``.

The gap noise of a ring (:class:`stabtools.sim.initial.InitialCondition`) is
``numpy.random.default_rng([seed, 0]).normal(0.0, scale, m)``.  Building one generator costs about 15 µs, most
of it in :class:`numpy.random.SeedSequence` and in seeding :class:`numpy.random.PCG64`; for a batch of
thousands of rings that was half the set-up of a simulation.  :func:`normal_rows` gives the same rows
bit for bit: it hashes all the seeds at once, vectorised over the rings, with ``SeedSequence``'s published
algorithm (numpy's ``bit_generator.pyx``: ``hashmix``, ``mix``, ``mix_entropy`` and ``generate_state``, NEP 19's
stable seeding), seeds one PCG64 per ring from those words as ``PCG64`` does (``pcg_setseq_128_srandom_r``),
and draws each row from one reused generator.

It checks itself once per process against numpy (:func:`fast_path_available`); if this numpy seeds
differently, every row comes from ``default_rng`` as before.  Seeds outside ``[0, 2**32)`` and small batches
(where numpy's per-call overhead of the vectorised hash is larger than what it saves) also use ``default_rng``.

May import: numpy (layer ``core``).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

__all__ = ["fast_path_available", "normal_rows"]

# numpy/random/bit_generator.pyx (SeedSequence)
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R = 0xCA01F9DD, 0x4973F715
_M32 = 0xFFFFFFFF
# numpy/random/src/pcg64/pcg64.h: PCG_DEFAULT_MULTIPLIER_HIGH, _LOW
_MULT128 = (2549297995355413924 << 64) + 4865540595714422341
_M128 = (1 << 128) - 1
#: Batches smaller than this draw through ``default_rng`` (the vectorised hash has a fixed cost of ~60 numpy calls).
MIN_BATCH = 16


def _state_words(seeds: np.ndarray) -> np.ndarray:
    """``SeedSequence([seed, 0]).generate_state(4, np.uint64)`` for each seed (``uint32`` array): ``(n, 4)``."""
    n = seeds.size
    hc = _INIT_A

    def hashmix(val):
        nonlocal hc
        val = val ^ np.uint32(hc)
        hc = (hc * _MULT_A) & _M32
        val = val * np.uint32(hc)
        return val ^ (val >> np.uint32(16))

    def mix(x, y):
        r = np.uint32(_MIX_L) * x - np.uint32(_MIX_R) * y
        return r ^ (r >> np.uint32(16))

    zero = np.zeros(n, np.uint32)
    pool = [hashmix(seeds), hashmix(zero), hashmix(zero), hashmix(zero)]  # entropy [seed, 0], pool of 4
    for src in range(4):
        for dst in range(4):
            if src != dst:
                pool[dst] = mix(pool[dst], hashmix(pool[src]))
    hb = _INIT_B
    out = np.empty((n, 8), np.dtype("<u4"))
    for j in range(8):
        v = pool[j % 4] ^ np.uint32(hb)
        hb = (hb * _MULT_B) & _M32
        v = v * np.uint32(hb)
        out[:, j] = v ^ (v >> np.uint32(16))
    return out.view(np.dtype("<u8"))


def _pcg_state(words) -> dict:
    """``PCG64``'s state dict after seeding with the four ``uint64`` words of a seed sequence."""
    initstate = (int(words[0]) << 64) | int(words[1])
    initseq = (int(words[2]) << 64) | int(words[3])
    inc = ((initseq << 1) | 1) & _M128
    state = (((inc + initstate) & _M128) * _MULT128 + inc) & _M128
    return {"bit_generator": "PCG64", "state": {"state": state, "inc": inc}, "has_uint32": 0, "uinteger": 0}


def _fast_rows(seeds: Sequence[int], scales: Sequence[float], m: int) -> list[np.ndarray]:
    words = _state_words(np.asarray(seeds, dtype=np.uint32)).tolist()
    bg = np.random.PCG64()
    gen = np.random.Generator(bg)
    rows = []
    for w, scale in zip(words, scales, strict=True):
        bg.state = _pcg_state(w)
        rows.append(gen.normal(0.0, scale, m))
    return rows


@functools.lru_cache(maxsize=1)
def fast_path_available() -> bool:
    """Whether this numpy seeds as :func:`normal_rows`' vectorised path assumes (checked once, on a few seeds).

    Returns
    -------
    bool
        ``True``: the rows are bit-identical to ``default_rng([seed, 0]).normal(...)``.
    """
    seeds = [0, 1, 12345, 2**32 - 1] + list(range(2, 2 + MIN_BATCH))
    try:
        fast = _fast_rows(seeds, [0.5] * len(seeds), 7)
    except Exception:  # pragma: no cover - a numpy without the PCG64 state layout
        return False
    return all(np.array_equal(r, np.random.default_rng([s, 0]).normal(0.0, 0.5, 7)) for s, r in zip(seeds, fast))


def normal_rows(seeds: Sequence, scales: Sequence[float], m: int) -> list[np.ndarray]:
    """``[numpy.random.default_rng([seed, 0]).normal(0.0, scale, m) for seed, scale in zip(seeds, scales)]``.

    The same numbers bit for bit, about three times faster for a batch (see the module docstring).

    Parameters
    ----------
    seeds : sequence
        One seed per row (an ``int`` in ``[0, 2**32)`` takes the vectorised path; anything else that
        ``default_rng`` accepts is passed to it).
    scales : sequence of float
        Standard deviation of each row (e.g. the gap noise [m]).
    m : int
        Draws per row (the ring's vehicles).

    Returns
    -------
    list of ndarray
        One ``(m,)`` row per seed.
    """
    seeds, scales = list(seeds), list(scales)
    ok = (len(seeds) >= MIN_BATCH
          and all(type(s) is int or (isinstance(s, np.integer) and not isinstance(s, np.bool_)) for s in seeds)
          and all(0 <= int(s) <= _M32 for s in seeds) and fast_path_available())
    if not ok:
        return [np.random.default_rng([s, 0]).normal(0.0, sc, m) for s, sc in zip(seeds, scales, strict=True)]
    return _fast_rows([int(s) for s in seeds], scales, m)
