"""The network's random generator, SplitMix64 (`controllers.rng`), against its definition.

The expected numbers below were not computed by the code under test: they were printed once
(2026-12-19) by a one-off C program that transcribes the published reference codes literally,
Vigna's ``splitmix64.c`` (``uint64_t z = (x += 0x9e3779b97f4a7c15); z = (z ^ (z >> 30)) *
0xbf58476d1ce4e5b9; z = (z ^ (z >> 27)) * 0x94d049bb133111eb; return z ^ (z >> 31);`` with
``x = seed``) and Lemire's ``nearlydivisionless(s)`` (ACM TOMACS 2019, with ``__uint128_t``),
built with gcc; the doubles as ``(double)(next() >> 11) * 0x1.0p-53`` printed with ``%.17g``
(which reads back as the same double). Each row starts from a fresh generator.
``tests/compiled/test_native_core.py`` checks the C implementation (``fmus/compiled/rng.c``)
against the same table.
"""

from __future__ import annotations

import pickle

import pytest

from wavecosim.controllers.rng import MASK64, SplitMix64

#: seed -> the first 8 outputs of next()
NEXT = {
    0: [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F, 0xF88BB8A8724C81EC,
        0x1B39896A51A8749B, 0x53CB9F0C747EA2EA, 0x2C829ABE1F4532E1, 0xC584133AC916AB3C],
    12345: [0x22118258A9D111A0, 0x346EDCE5F713F8ED, 0x1E9A57BC80E6721D, 0x2D160E7E5C3F42CA,
            0x81C2E6DC980D78EB, 0x5647E55AD933F62E, 0x1F6622B40CB38E42, 0x6E7411B06820371C],
}
#: seed -> the first 8 doubles, (next() >> 11) * 2**-53
DOUBLES = {
    0: [0.88331080821364261, 0.43152799704850997, 0.026433771592597743, 0.97088197815382848,
        0.10634669156721244, 0.32732576421812576, 0.17386786595968284, 0.77154655633156699],
    12345: [0.13307966866142729, 0.20481663336165912, 0.11954258300911547, 0.17611780724496118,
            0.50688021550745599, 0.33703454463939386, 0.12265221496336498, 0.43145857388310627],
}
#: seed -> the first 8 integers in [-3, 3] (Lemire, n = 7: -3 + nearlydivisionless(7))
INTS = {
    0: [3, 0, -3, 3, -3, -1, -2, 2],
    12345: [-3, -2, -3, -2, 0, -1, -3, 0],
}
#: seed -> 8 integers in [0, 2**62] (n = 2**62 + 1, so t = 2**62 - 3 and about one draw in
#: four is rejected), the number of next() outputs they took and the state after them
WIDE = {
    0: ([4073552104164651884, 1990071630548588925, 121904254867886419, 4477402844195135611,
         490437550606523686, 1509523650315790522, 801824006500076728, 3558130466400086735],
        8, 0xF1BBCDCBFA53E0A8),
    12345: ([944550004415331899, 551292858669833351, 812200029267677362, 2337572402873196091,
             1554297497240534411, 565633504875701136, 1989751472707341767, 4000738729375629236],
            10, 0x2E2AC13EF8E9090B),
}
GAMMA = 0x9E3779B97F4A7C15


@pytest.mark.parametrize("seed", sorted(NEXT))
def test_the_first_outputs_are_those_of_the_reference_code(seed):
    g = SplitMix64(seed)
    assert [g.next64() for _ in range(8)] == NEXT[seed]
    assert g.getstate() == (seed + 8 * GAMMA) & MASK64       # the state only adds gamma
    g = SplitMix64(seed)
    assert [g.random() for _ in range(8)] == DOUBLES[seed]
    g = SplitMix64(seed)
    assert [g.randint(-3, 3) for _ in range(8)] == INTS[seed]


@pytest.mark.parametrize("seed", sorted(WIDE))
def test_a_wide_range_rejects_as_lemires_method_does(seed):
    """Seed 12345 rejects two of its first ten outputs: the result and the state after it
    are those of the reference (the rejection loop consumes exactly what it should)."""
    values, draws, state = WIDE[seed]
    g = SplitMix64(seed)
    assert [g.randint(0, 2 ** 62) for _ in range(8)] == values
    assert g.getstate() == state == (seed + draws * GAMMA) & MASK64


def test_the_doubles_and_integers_are_derived_from_the_outputs_as_defined():
    """random() = (next() >> 11) 2**-53 and randint = lo + (next() n >> 64) (when not rejected),
    for 2000 outputs of another seed: the definition, not just the table."""
    a, b = SplitMix64(2 ** 31 - 1), SplitMix64(2 ** 31 - 1)
    for _ in range(1000):
        x = a.next64()
        assert b.random() == (x >> 11) * 2.0 ** -53
        assert 0.0 <= (x >> 11) * 2.0 ** -53 < 1.0
    for lo, hi in ((-3, 3), (-30, 30), (0, 0), (5, 6)):
        x = a.next64()
        assert b.randint(lo, hi) == lo + ((x * (hi - lo + 1)) >> 64)


def test_integers_are_in_range_and_uniform():
    """70 000 draws in [-3, 3]: every value 10 000 times within 4 standard deviations (95)."""
    g = SplitMix64(7)
    counts = {v: 0 for v in range(-3, 4)}
    for _ in range(70000):
        counts[g.randint(-3, 3)] += 1
    assert set(counts) == set(range(-3, 4))
    assert all(abs(c - 10000) < 4 * (70000 * (1 / 7) * (6 / 7)) ** 0.5 for c in counts.values())
    assert SplitMix64(1).randint(4, 4) == 4
    top = 2 ** 63 - 1
    assert 0 <= SplitMix64(1).randint(0, top) <= top


def test_state_round_trip_and_refusals():
    g = SplitMix64(99)
    g.next64()
    saved = pickle.loads(pickle.dumps(g.getstate()))
    first = [g.random() for _ in range(5)]
    h = SplitMix64()
    h.setstate(saved)
    assert [h.random() for _ in range(5)] == first
    for bad in (-1, 2 ** 64, 1.0, True, "1"):
        with pytest.raises(ValueError):
            SplitMix64(bad)
    for lo, hi in ((1, 0), (0, 2 ** 63)):
        with pytest.raises(ValueError, match="hi - lo < 2"):
            SplitMix64(0).randint(lo, hi)
