"""An imperfect network between C#1 and C#2, and the passivity controller (SPEC section 9).

One :class:`NetworkChannel` is one direction of the link. It carries one packet per sample:
packet k is sent at sample k and arrives at sample ``k + N_k`` with ``N_k >= 1`` (constant
``N = T_d/dt``, or ``N + j_k`` with seeded uniform jitter, or a congestion sawtooth
``n_min + floor((k mod cycle) fill) (+ j_k)``, or from a trace of per-packet delays, clipped to
declared bounds), unless it is lost (Bernoulli or Gilbert-Elliott; the draws come from the
channel's own generator, SplitMix64 of `controllers.rng`, seeded by its ``seed``). At each
sample the receiver uses the newest packet by send index that has arrived; older late arrivals
are dropped; with nothing new the loss policy holds the last wave or sends a zero wave.

The passivity controller (time-domain passivity in the wave domain, refs [7], [10]): each
packet carries the sender's cumulative sent wave energy ``S[k] = sum_{j<=k} dt |w[j]|^2/2``;
the receiver keeps its received energy ``R`` and the largest ``S*`` heard, and passes
``w' = w`` if ``R + dt |w|^2/2 <= S*``, else ``w`` scaled to the energy left,
``|w'| = sqrt(2 max(0, S* - R)/dt)`` (``sign(w) sqrt(...)`` for one wave). So ``R <= S*``: the
direction never delivers more energy than was sent.

The channel energy of section 7 is, in the wave domain, ``sent - received`` summed over both
directions (the power at a port is ``|u|^2/2 - |v|^2/2``).
"""

from __future__ import annotations

import math
import sys
from typing import Any, Mapping, Sequence

from ..parameters import Parameter, ParameterError, ParameterSet, whole_multiple
from .parameters import CONTROL_PARAMETERS, delay_samples
from .rng import SplitMix64

__all__ = ["NETWORK_PARAMETERS", "LOSS_POLICIES", "PASSIVITY_MODES", "NetworkChannel",
           "PASSIVITY_GUARD"]

#: What the receiver applies at a sample where no new packet arrived.
LOSS_POLICIES = ("hold", "zero")
#: The passivity controller is switched on or off.
PASSIVITY_MODES = ("on", "off")

#: Relative slack of the passivity test ``R + e <= S* (1 + guard)``. With a constant delay
#: the receiver adds the same packet energies in the same order as the sender, so ``R + e``
#: equals ``S*`` exactly; the guard keeps that equality from ever clipping even if one side
#: rounds differently, and lets ``R`` exceed ``S*`` by at most a few ulps.
PASSIVITY_GUARD = 4.0 * sys.float_info.epsilon

NETWORK_PARAMETERS = ParameterSet("network", [
    Parameter("jitter", "s", "half-width of the uniform per-packet delay jitter around T_d "
              "(a whole number of samples)", 0.0, low=0.0, high=10.0),
    Parameter("delay_min", "s", "smallest per-packet delay; 0 = the least the link can carry "
              "(one sample more than the stepping scheme adds around the channel)", 0.0, low=0.0, high=10.0),
    Parameter("delay_max", "s", "largest per-packet delay; 0 = T_d + jitter", 0.0, low=0.0,
              high=20.0),
    Parameter("queue_fill", "", "congestion: each packet's delay exceeds the previous one's by "
              "this many samples, from delay_min up to delay_max, where the queue flushes and "
              "it starts again (a sawtooth; jitter is added on top); 0 = no congestion", 0.0,
              low=0.0, high=10.0),
    Parameter("loss", "", "probability that a packet is lost (Bernoulli, independent)", 0.0,
              low=0.0, high=1.0),
    Parameter("p_gb", "", "Gilbert-Elliott probability per packet good -> bad (packets are lost "
              "in the bad state); 0 = no bursty loss", 0.0, low=0.0, high=1.0),
    Parameter("p_bg", "", "Gilbert-Elliott probability per packet bad -> good (mean burst "
              "length 1/p_bg packets)", 1.0, low=0.0, low_open=True, high=1.0),
    Parameter("loss_policy", "", "wave used when no new packet arrived: 'hold' the last one or "
              "'zero'", "hold", kind="choice", choices=LOSS_POLICIES),
    Parameter("passivity", "", "passivity controller on the received waves", "off",
              kind="choice", choices=PASSIVITY_MODES),
    Parameter("seed", "", "seed of the channel's own random generator, SplitMix64 started at "
              "state = seed (a scenario's second direction takes seed + 1)", 0, low=0,
              high=2.0 ** 31 - 1, kind="int"),
])


def _energy(dt: float, w: Sequence[float]) -> float:
    """Wave energy of one packet, ``dt |w|^2 / 2`` (sender and receiver use this one formula)."""
    s = 0.0
    for x in w:
        s += x * x
    return 0.5 * dt * s


def _samples(name: str, value: float, dt: float) -> int:
    n, ratio = whole_multiple(value, dt)
    if n is None:
        raise ParameterError(
            f"network parameter '{name}' = {value:g} s is not a whole number of sample periods "
            f"dt = {dt:g} s ({name}/dt = {ratio:.6g})", parameter=name, value=value,
            owner="network")
    return n


class NetworkChannel:
    """One direction of an imperfect link: delay, jitter, loss, newest-wins, passivity.

    Parameters
    ----------
    dt : float
        Sample period [s] (declared in ``CONTROL_PARAMETERS``).
    T_d : float
        Nominal one-way delay [s] of the link, a whole number ``>= hidden + 1`` of samples.
    w0 : sequence of float
        The wave that fills the line at the start: ``N = T_d/dt - hidden`` packets with send
        indices ``-N .. -1``
        that arrive at samples ``0 .. N-1`` (never jittered nor lost). They count as sent
        before sample 0, in ``sent`` and in the energies the packets carry. Its length is the
        packet width (one wave per C#2 joint).
    params : mapping, optional
        Values of ``NETWORK_PARAMETERS`` (defaults for the rest).
    trace : sequence of int, optional
        Per-packet delays in samples, used instead of the jitter for packets 0, 1, ...
        (repeated from its start when exhausted), clipped to the bounds.
    hidden : int, optional
        Samples of every packet's delay that lie outside the channel: the steps the stepping
        scheme adds on the connections into and out of it. ``T_d``, the jitter, the bounds and
        the trace are those of the whole link; the channel holds each packet ``hidden``
        samples less (so the least delay a link can carry is ``hidden + 1`` samples).

    Raises
    ------
    ParameterError
        Naming the parameter, its value and the expected range.

    Notes
    -----
    Call :meth:`step` once per sample with the wave sent at that sample; it returns the wave
    the receiver uses at that sample (from packets sent earlier). Random draws per packet, from
    the channel's own SplitMix64 (`controllers.rng`, started at ``state = seed``), in this
    order: the jitter ``randint(-J, J)`` (when ``jitter > 0`` and no trace; J in samples), then
    the loss: Bernoulli when ``loss > 0`` (lost if ``random() < loss``), or one Gilbert-Elliott
    transition when ``p_gb > 0``, starting good (good -> bad if ``random() < p_gb``, bad -> good
    if ``random() < p_bg``; lost while bad). ``hold`` repeats the wave of the last packet used
    (before the passivity controller).

    Energies (wave domain, same unit as ``dt |w|^2``), all cumulative and including the start:
    ``sent`` (the sender's S), ``received`` (R, what left the channel), ``raw_received`` (what
    would have left it without the controller, on the same packets), ``heard`` (S*),
    ``removed`` (``raw_received - received``), ``generated_peak`` (the largest
    ``raw_received - sent`` so far, 0 unless the network on its own made energy).
    """

    __slots__ = ("dt", "hidden", "link", "N", "width", "fill", "cycle", "n_min", "n_max", "J", "trace", "loss", "p_gb", "p_bg",
                 "hold", "passive", "seed", "_rng", "k", "_arrivals", "last_index", "last_value",
                 "bad", "sent", "received", "raw_received", "heard", "removed", "generated_peak",
                 "n_sent", "n_lost", "n_used", "n_dropped", "n_empty", "n_clipped", "_zero")

    def __init__(self, dt: float, T_d: float, w0: Sequence[float] = (0.0,),
                 params: Mapping[str, Any] | None = None, *, trace: Sequence[int] | None = None,
                 hidden: int = 0):
        p = NETWORK_PARAMETERS.validate(params)
        self.dt = CONTROL_PARAMETERS["dt"].validate(dt, "network")
        self.hidden = int(hidden)
        self._delays(p, T_d)
        self._losses(p)
        self.trace = self._trace(trace, p)
        w0 = tuple(float(x) for x in w0)
        if not w0:
            raise ParameterError("network initial wave 'w0': expected at least one value",
                                 parameter="w0", value=w0, owner="network")
        self.width = len(w0)
        self._zero = (0.0,) * self.width
        # the start: N packets sent before sample 0, arriving at samples 0 .. N-1
        self.sent = 0.0
        self._arrivals: dict[int, list[tuple[int, tuple[float, ...], float]]] = {}
        e0 = _energy(self.dt, w0)
        N = self.N
        for i in range(-N, 0):
            self.sent += e0
            self._arrivals[i + N] = [(i, w0, self.sent)]
        self.k = 0
        self.last_index = -N - 1
        self.last_value = w0
        self.bad = False
        self.received = self.raw_received = self.heard = self.removed = 0.0
        self.generated_peak = 0.0
        self.n_sent = self.n_lost = self.n_used = self.n_dropped = self.n_empty = 0
        self.n_clipped = 0

    def _delays(self, p: Mapping[str, Any], T_d: float) -> None:
        """The delay model in whole samples: nominal, jitter, bounds (all of the whole link,
        ``hidden`` samples of which lie outside the channel)."""
        link = delay_samples(T_d, self.dt)
        least = self.hidden + 1
        if link < least:
            raise ParameterError(
                f"network parameter 'T_d' = {T_d:g} s: expected at least {least} sample "
                f"period(s) dt = {self.dt:g} s (a packet arrives at the earliest one sample "
                f"after it is sent" + (f", and the stepping scheme adds {self.hidden}"
                                       if self.hidden else "") + ")",
                parameter="T_d", value=T_d, owner="network")
        self.link = link
        self.N = link - self.hidden           # samples the channel itself holds a packet
        self.J = _samples("jitter", p["jitter"], self.dt)
        self.fill = p["queue_fill"]
        self.n_min = least if not p["delay_min"] else _samples("delay_min", p["delay_min"], self.dt)
        self.n_max = (link + self.J if not p["delay_max"]
                      else _samples("delay_max", p["delay_max"], self.dt))
        if self.n_min < least:
            raise ParameterError(
                f"network parameter 'delay_min' = {p['delay_min']:g} s: expected at least "
                f"{least} sample period(s) dt = {self.dt:g} s" + (
                    f" (the stepping scheme adds {self.hidden} to every packet)"
                    if self.hidden else ""),
                parameter="delay_min", value=p["delay_min"], owner="network")
        if not self.n_min <= link <= self.n_max:
            name, value = ("delay_max", p["delay_max"]) if link > self.n_max else ("delay_min",
                                                                                 p["delay_min"])
            raise ParameterError(
                f"network parameter '{name}' = {value:g} s: expected delay_min <= T_d <= "
                f"delay_max, with T_d = {T_d:g} s ({self.n_min * self.dt:g} <= {T_d:g} <= "
                f"{self.n_max * self.dt:g} s)", parameter=name, value=value, owner="network")
        # the congestion sawtooth: packets per cycle from delay_min to delay_max
        self.cycle = (math.ceil((self.n_max - self.n_min + 1) / self.fill) if self.fill else 0)

    def _losses(self, p: Mapping[str, Any]) -> None:
        if p["loss"] > 0.0 and p["p_gb"] > 0.0:
            raise ParameterError(
                f"network parameters 'loss' = {p['loss']:g} and 'p_gb' = {p['p_gb']:g}: expected "
                f"one loss model, Bernoulli (loss > 0) or Gilbert-Elliott (p_gb > 0), not both",
                parameter="loss", value=p["loss"], owner="network")
        self.loss, self.p_gb, self.p_bg = p["loss"], p["p_gb"], p["p_bg"]
        self.hold = p["loss_policy"] == "hold"
        self.passive = p["passivity"] == "on"
        self.seed = p["seed"]
        self._rng = SplitMix64(self.seed)

    def _trace(self, trace: Sequence[int] | None, p: Mapping[str, Any]):
        if trace is None:
            return None
        for name in ("jitter", "queue_fill"):
            if p[name]:
                raise ParameterError(
                    f"network parameter '{name}' = {p[name]:g}: expected 0 with a delay trace "
                    f"(the trace gives every packet's delay)", parameter=name, value=p[name],
                    owner="network")
        trace = tuple(trace)
        bad = [d for d in trace if isinstance(d, bool) or not isinstance(d, int) or d < 1]
        if not trace or bad:
            raise ParameterError(
                f"network delay trace: expected whole numbers of samples >= 1, got "
                f"{bad[0] if bad else 'an empty trace'!r}", parameter="trace",
                value=bad[0] if bad else trace, owner="network")
        return trace

    # -- one sample --------------------------------------------------------------------------
    def step(self, w: Sequence[float]) -> tuple[float, ...]:
        """Sample k: return the wave the receiver uses now, then send ``w`` as packet k."""
        k = self.k
        dt = self.dt
        # receive: the newest arrival wins, older ones (and any older than the last used) drop
        arrived = self._arrivals.pop(k, None)
        new = None
        if arrived is not None:
            for packet in arrived:
                if packet[2] > self.heard:
                    self.heard = packet[2]
                if packet[0] > self.last_index and (new is None or packet[0] > new[0]):
                    new = packet
            self.n_dropped += len(arrived) - (new is not None)
        if new is not None:
            self.last_index, self.last_value = new[0], new[1]
            out = new[1]
            self.n_used += 1
        else:
            self.n_empty += 1
            out = self.last_value if self.hold else self._zero
        e = _energy(dt, out)
        self.raw_received += e
        if self.passive and not self.received + e <= self.heard + PASSIVITY_GUARD * self.heard:
            left = self.heard - self.received
            if left > 0.0 and e > 0.0:
                scale = math.sqrt(left / e)     # |w'| = sqrt(2 left / dt) = |w| sqrt(left / e)
                out = tuple(x * scale for x in out)
            else:
                out = self._zero
            e_clipped = _energy(dt, out)
            self.removed += e - e_clipped
            e = e_clipped
            self.n_clipped += 1
        self.received += e
        # send packet k
        w = tuple(float(x) for x in w)
        if len(w) != self.width:
            raise ValueError(f"network channel: packet {k} has {len(w)} waves, expected "
                             f"{self.width} (the width of w0)")
        self.sent += _energy(dt, w)
        self.n_sent += 1
        delay = self._delay(k)
        if self._lost():
            self.n_lost += 1
        else:
            self._arrivals.setdefault(k + delay, []).append((k, w, self.sent))
        if self.raw_received - self.sent > self.generated_peak:
            self.generated_peak = self.raw_received - self.sent
        self.k = k + 1
        return out

    def _delay(self, k: int) -> int:
        """Samples packet k spends in the channel (its link delay less the hidden part)."""
        if self.trace is not None:
            n = self.trace[k % len(self.trace)]
        elif self.fill:
            n = self.n_min + math.floor((k % self.cycle) * self.fill)
            if self.J:
                n += self._rng.randint(-self.J, self.J)
        elif self.J:
            n = self.link + self._rng.randint(-self.J, self.J)
        else:
            return self.N
        return min(max(n, self.n_min), self.n_max) - self.hidden

    def _lost(self) -> bool:
        if self.p_gb > 0.0:
            if self.bad:
                if self._rng.random() < self.p_bg:
                    self.bad = False
            elif self._rng.random() < self.p_gb:
                self.bad = True
            return self.bad
        return self.loss > 0.0 and self._rng.random() < self.loss

    # -- energy and state --------------------------------------------------------------------
    def in_transit(self) -> float:
        """Energy of this direction, sent minus delivered (``>= 0`` when passive)."""
        return self.sent - self.received

    @property
    def capacity(self) -> int:
        """The most packets in flight between two samples: every packet arrives within
        ``n_max - hidden`` samples of its sending (so do the start's ``N``)."""
        return self.n_max - self.hidden

    def in_flight(self) -> list[tuple[int, int, tuple[float, ...], float]]:
        """The packets in flight as ``(arrival sample, send index, waves, sender's energy)``,
        by arrival then send index (the order of the state)."""
        return [(t, i, w, S) for t in sorted(self._arrivals)
                for i, w, S in sorted(self._arrivals[t])]

    def get_state(self) -> tuple:
        """The whole state as one flat tuple of ``STATE`` slots (`fmus.network_block` declares
        them; the compiled channel has the same): the sample ``k``, the last send index used,
        the Gilbert-Elliott state, the generator's 64-bit state as its high and low 32-bit
        halves, the six energies, the six counters, the last wave, the number of packets in
        flight, then per packet (``capacity`` rows, by arrival then send index, unused rows
        zero) its arrival sample, send index, sender's energy and waves. Integers are ints.
        Restoring it continues bit for bit."""
        P, width = self.capacity, self.width
        flight = self.in_flight()
        pad = P - len(flight)
        rng = self._rng.getstate()
        return (self.k, self.last_index, int(self.bad), rng >> 32, rng & 0xFFFFFFFF,
                self.sent, self.received, self.raw_received, self.heard, self.removed,
                self.generated_peak,
                self.n_sent, self.n_lost, self.n_used, self.n_dropped, self.n_empty,
                self.n_clipped, *self.last_value, len(flight),
                *(p[0] for p in flight), *(0,) * pad,
                *(p[1] for p in flight), *(0,) * pad,
                *(p[3] for p in flight), *(0.0,) * pad,
                *(x for p in flight for x in p[2]), *(0.0,) * (pad * width))

    def state_size(self) -> int:
        """The number of slots of :meth:`get_state`."""
        return 18 + self.width + self.capacity * (3 + self.width)

    def set_state(self, state: Sequence[float]) -> None:
        """Restore a :meth:`get_state` (ints or whole floats where it holds integers).

        Raises
        ------
        ValueError
            For a state this channel cannot be in (the wrong length, a non-whole or
            out-of-range integer, a packet that would arrive outside the next
            ``capacity`` samples or after more than ``capacity`` samples in flight), naming
            the slot and its value; the channel is unchanged.
        """
        P, width = self.capacity, self.width
        s = list(state)
        if len(s) != self.state_size():
            raise ValueError(f"network: not a state of this channel ({len(s)} values, "
                             f"expected {self.state_size()})")
        big = 2 ** 53

        def whole(name, x, low, high):
            if not (isinstance(x, (int, float)) and not isinstance(x, bool) and low <= x <= high
                    and x == int(x)):
                raise ValueError(f"network: not a state of this channel ({name} = {x!r}: "
                                 f"expected a whole number in [{low}, {high}])")
            return int(x)
        k = whole("k", s[0], 0, big)
        last_index = whole("last_index", s[1], -big, big)
        bad = whole("bad", s[2], 0, 1)
        hi, lo = whole("rng.hi", s[3], 0, 2 ** 32 - 1), whole("rng.lo", s[4], 0, 2 ** 32 - 1)
        energies = tuple(float(x) for x in s[5:11])
        names = ("n_sent", "n_lost", "n_used", "n_dropped", "n_empty", "n_clipped")
        counters = tuple(whole(n, x, 0, big) for n, x in zip(names, s[11:17]))
        at = 17
        last_value = tuple(float(x) for x in s[at:at + width])
        at += width
        n = whole("in_flight", s[at], 0, P)
        at += 1
        arrival, index, energy = s[at:at + P], s[at + P:at + 2 * P], s[at + 2 * P:at + 3 * P]
        waves = s[at + 3 * P:]
        arrivals: dict[int, list] = {}
        for j in range(n):
            t = whole(f"arrival@{j + 1}", arrival[j], k, k + P - 1)
            i = whole(f"index@{j + 1}", index[j], t - P, min(t, k) - 1)
            arrivals.setdefault(t, []).append(
                (i, tuple(float(x) for x in waves[j * width:(j + 1) * width]), float(energy[j])))
        self.k, self.last_index, self.bad = k, last_index, bool(bad)
        self._rng.setstate((hi << 32) | lo)
        (self.sent, self.received, self.raw_received, self.heard, self.removed,
         self.generated_peak) = energies
        (self.n_sent, self.n_lost, self.n_used, self.n_dropped, self.n_empty,
         self.n_clipped) = counters
        self.last_value = last_value
        self._arrivals = arrivals
