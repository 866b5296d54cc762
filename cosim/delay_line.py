"""The delay line of a connection: a ring buffer of one producer output, pushed once per
producer step, read ``back`` pushes behind the newest (`cosim.algorithm`)."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["DelayLine"]


class DelayLine:
    """Ring buffer of one producer output; `read` returns the value `back` pushes ago."""

    __slots__ = ("values", "head", "back", "size")

    def __init__(self, back: int):
        self.size = back + 1
        self.back = back
        self.values = [0.0] * self.size
        self.head = 0

    def fill(self, value: float) -> None:
        values = self.values
        for i in range(self.size):
            values[i] = value
        self.head = 0

    def push(self, value: float) -> None:
        head = self.head + 1
        if head == self.size:
            head = 0
        self.values[head] = value
        self.head = head

    def read(self) -> float:
        return self.values[self.head - self.back]  # negative index wraps: back < size

    def chronological(self) -> list[float]:
        """The contents oldest first: entry i was pushed ``size - 1 - i`` pushes ago."""
        values, oldest = self.values, self.head - self.back
        return [values[oldest + i] for i in range(self.size)]   # negative indices wrap

    def set_chronological(self, contents: Sequence[float]) -> None:
        values, oldest = self.values, self.head - self.back
        for i, value in enumerate(contents):
            values[oldest + i] = value
