"""The network block: one direction of an imperfect link (`controllers.network`) behind named
scalar inputs and outputs, so a scenario can put it on any of its delayed connections and an
FMU importer can run it like the delay line.

Standard library and the core packages only: this module travels inside every FMU.
"""

from __future__ import annotations

import re
from typing import Sequence

from ..controllers.network import NETWORK_PARAMETERS, NetworkChannel
from ..parameters import ParameterError, whole_multiple
from .block import LINK_PARAMETERS, Block, samples_per_step
from .layout import Group as G, Layout, Shape

__all__ = ["NetworkBlock", "LINK_PARAMETERS", "NETWORK_MONITORS", "read_delay_trace"]

#: The block's monitors after its signals, all cumulative since the start, in J.
NETWORK_MONITORS = ("E_sent", "E_received", "E_removed", "E_generated", "n_lost")


#: One delay of a trace file: a decimal number of seconds (an optional sign, digits with an
#: optional decimal point or a point and digits, an optional exponent), ASCII only.
_DELAY = re.compile(rb"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")
#: The blanks around a delay (C's isspace less the line end).
_BLANKS = b" \t\r\v\f"


def read_delay_trace(path: str, dt: float) -> tuple[int, ...]:
    """Per-packet delays of a trace file, in whole samples of ``dt``.

    The format (defined here and read alike by ``fmus/compiled/network_block.c``): lines end
    at ``\\n``; on each, everything from ``#`` on is a comment and the blanks around the rest
    (space, tab, ``\\r``, ``\\v``, ``\\f``) are ignored; an empty line is skipped; any other
    line is one delay in seconds, a decimal number as `_DELAY` reads it (``0.006``, ``6e-3``,
    ``+60E-4``; no ``inf``, ``nan``, hexadecimal nor ``_``), which must be a whole number
    ``>= 1`` of samples of ``dt``.

    Raises
    ------
    ParameterError
        Naming the file, the line and the value when it cannot be read or is not a whole
        number of samples.
    """
    def bad(why: str, value=path) -> ParameterError:
        return ParameterError(f"network parameter 'delay_trace' = '{path}': {why}",
                              parameter="delay_trace", value=value, owner="network")
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise bad(f"cannot be read ({exc.strerror or exc})") from None
    out = []
    for number, line in enumerate(data.split(b"\n"), 1):
        text = line.split(b"#", 1)[0].strip(_BLANKS)
        if not text:
            continue
        if not _DELAY.fullmatch(text):
            shown = text.decode("utf-8", "replace")
            raise bad(f"line {number}: '{shown}' is not a delay in s", shown)
        value = float(text)
        n, ratio = whole_multiple(value, dt)
        if n is None or n < 1:
            raise bad(f"line {number}: {value:g} s is not a whole number >= 1 of sample periods "
                      f"dt = {dt:g} s ({ratio:.6g})", value)
        out.append(n)
    if not out:
        raise bad("holds no delay")
    return tuple(out)


class NetworkBlock(Block):
    """One direction of the link for ``size`` signals, sent as one packet per sample: after its
    step k, output ``y[i]`` is what the receiver uses at sample k (SPEC 9: delay, jitter, loss,
    newest-wins, hold/zero, passivity controller). At initialization the line is filled with the
    inputs, which are also the outputs before the first step; with a constant delay, no loss
    and the passivity controller off it is the delay line. Monitors: ``E_sent``,
    ``E_received``, ``E_removed`` (by the passivity controller), ``E_generated`` (what the
    network alone delivered beyond what was sent, ``max(0, raw received - sent)``), ``n_lost``."""

    kind = "network"
    LAYOUT = Layout(
        inputs=(G("u", "w"),),
        outputs=(G("y", "w"), *(G(m) for m in NETWORK_MONITORS)),
        # NetworkChannel.get_state (the packets in flight in P rows), then outputs, inputs
        state=(G("", ("k", "last_index", "bad", "rng.hi", "rng.lo"), c="clock", integer=True),
               G("", ("sent", "received", "raw_received", "heard", "removed",
                      "generated_peak"), c="energies"),
               G("", ("n_sent", "n_lost", "n_used", "n_dropped", "n_empty", "n_clipped"),
                 c="counters", integer=True),
               G("last_value", "w"),
               G("in_flight", integer=True),
               G("arrival", times="P", integer=True),
               G("index", times="P", integer=True),
               G("energy", times="P"),
               G("wave", "w", times="P"),
               G("y", "w"), G("u", "w")))
    parameters = ("dt", "T_d") + NETWORK_PARAMETERS.names() + LINK_PARAMETERS.names()
    description = ("Network channel (one direction): per-packet delay constant, uniformly "
                   "jittered or from a trace, Bernoulli or Gilbert-Elliott loss, newest packet "
                   "wins, hold or zero on loss, and the wave-domain passivity controller.")

    def __init__(self, p, size: int = 1):
        super().__init__(p)
        self.size = int(size)
        self.trace = (read_delay_trace(p["delay_trace"], p["dt"]) if p["delay_trace"] else None)
        self.u = [0.0] * self.size
        self.reset()
        self._declare(Shape((), w=self.size, P=self.channel.capacity))

    def reset(self, fill: Sequence[float] | None = None) -> None:
        p = self.p
        fill = list(self.u if fill is None else fill)
        self.channel = NetworkChannel(
            p["dt"], p["T_d"], fill, {name: p[name] for name in NETWORK_PARAMETERS.names()},
            trace=self.trace, hidden=p["latency_added"])
        self.y = fill

    def initialize(self) -> None:
        self.reset(fill=self.u)    # the line starts filled with the input's initial value

    def step(self, h: float) -> None:
        self.check_inputs()
        step = self.channel.step
        for _ in range(samples_per_step(h, self.p["dt"], self.kind)):
            self.y = step(self.u)

    def get_outputs(self) -> list[float]:
        c = self.channel
        return [*self.y, c.sent, c.received, c.removed, max(0.0, c.raw_received - c.sent),
                float(c.n_lost)]

    def get_state(self):
        return (*self.channel.get_state(), *self.y, *self.u)

    def set_state(self, state) -> None:
        state = list(state)
        w = self.size
        channel = state[:len(state) - 2 * w]
        if len(channel) != self.channel.state_size():
            raise ValueError(f"network: not a state of this channel ({len(state)} values, "
                             f"expected {self.channel.state_size() + 2 * w})")
        self.channel.set_state(channel)
        self.y = [float(x) for x in state[len(channel):len(channel) + w]]
        self.u = [float(x) for x in state[len(channel) + w:]]
