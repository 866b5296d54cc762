"""The network channel's random generator: SplitMix64, fixed by its definition.

One generator per direction of a link (`controllers.network.NetworkChannel`), implemented
twice from this definition: here in Python integers masked to 64 bits, and in C in
``fmus/compiled/rng.c``. Both give the same numbers because the definition fixes every bit; no
language's own generator is imitated. Standard library only (this module travels inside the
FMUs).

Definition (all arithmetic on unsigned 64-bit integers, i.e. modulo ``2**64``)::

    state    a 64-bit integer; seeding: state = seed (0 <= seed < 2**64)
    next():  state = state + 0x9E3779B97F4A7C15
             z = state
             z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9
             z = (z ^ (z >> 27)) * 0x94D049BB133111EB
             return z ^ (z >> 31)

This is SplitMix64 (Steele, Lea, Flood, "Fast splittable pseudorandom number generators",
OOPSLA 2014; the reference code is Vigna's ``splitmix64.c``), unchanged. The first output of
the seed 0 is ``next() = 0xE220A8397B1DCDAF``.

Derived draws, each consuming whole ``next()`` outputs and nothing else:

* ``random()``, a double in ``[0, 1)``: ``(next() >> 11) * 2**-53`` (the top 53 bits; the
  product is exact, so every language gets the same double). One output per draw.
* ``randint(lo, hi)``, an integer in ``[lo, hi]`` (``lo <= hi``, ``hi - lo < 2**63``), by
  Lemire's unbiased multiply-and-reject method (D. Lemire, "Fast random integer generation in
  an interval", ACM TOMACS 29(1), 2019): with ``n = hi - lo + 1``::

      m = next() * n                     (exact, a 128-bit product)
      if (m mod 2**64) < n:
          t = (2**64 - n) mod n          (= 2**64 mod n)
          while (m mod 2**64) < t:
              m = next() * n
      return lo + (m >> 64)

  One output per draw except with probability ``t / 2**64`` (for the network's ranges, e.g.
  ``n = 61``, below ``2**-58``: never in practice).

Seeding of the network: the channel's generator starts at ``state = seed`` (its ``seed``
parameter, 0 to ``2**31 - 1``); a scenario's directions are seeded ``seed``, ``seed + 1``, ... in
the order its network components are laid (`cosim.app.system.network`), so each direction has
its own stream.
"""

from __future__ import annotations

__all__ = ["SplitMix64", "MASK64", "GAMMA"]

#: 2**64 - 1: every result is reduced modulo 2**64.
MASK64 = 0xFFFFFFFFFFFFFFFF
#: The increment of the state (the odd integer closest to 2**64 / golden ratio).
GAMMA = 0x9E3779B97F4A7C15
_TWO_64 = 1 << 64


class SplitMix64:
    """SplitMix64 with the draws of the module's definition: ``next64``, ``random``,
    ``randint``; its whole state is one integer (``getstate``/``setstate``).

    Parameters
    ----------
    seed : int
        The initial state, ``0 <= seed < 2**64``.

    Raises
    ------
    ValueError
        For a seed that is no integer in that range.
    """

    __slots__ = ("state",)

    def __init__(self, seed: int = 0):
        self.setstate(seed)

    def next64(self) -> int:
        """The next 64-bit output (the definition's ``next()``)."""
        # the constants written out (not module names): this runs once per packet
        z = self.state = (self.state + 0x9E3779B97F4A7C15) & 0xFFFFFFFFFFFFFFFF
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & 0xFFFFFFFFFFFFFFFF
        return z ^ (z >> 31)

    def random(self) -> float:
        """A double in ``[0, 1)``: ``(next() >> 11) * 2**-53``."""
        # the constants written out (not module names): this runs once per packet
        z = self.state = (self.state + 0x9E3779B97F4A7C15) & 0xFFFFFFFFFFFFFFFF
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & 0xFFFFFFFFFFFFFFFF
        return ((z ^ (z >> 31)) >> 11) * 1.1102230246251565e-16     # 2**-53

    def randint(self, lo: int, hi: int) -> int:
        """An integer in ``[lo, hi]`` by Lemire's method (``hi - lo < 2**63``)."""
        n = hi - lo + 1
        if not 1 <= n <= 1 << 63:
            raise ValueError(f"randint({lo}, {hi}): expected lo <= hi and hi - lo < 2**63")
        m = self.next64() * n
        if m & MASK64 < n:
            t = (_TWO_64 - n) % n
            while m & MASK64 < t:
                m = self.next64() * n
        return lo + (m >> 64)

    def getstate(self) -> int:
        """The whole state: one integer in ``[0, 2**64)``."""
        return self.state

    def setstate(self, state: int) -> None:
        if isinstance(state, bool) or not isinstance(state, int) or not 0 <= state <= MASK64:
            raise ValueError(f"SplitMix64 state {state!r}: expected an integer from 0 to "
                             "2**64 - 1")
        self.state = state
