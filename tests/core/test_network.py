"""The imperfect network channel and the passivity controller (SPEC section 9, issue 17 core).

What is held to which tolerance:

* constant delay, no jitter, no loss: bit for bit equal to a plain ring buffer of N samples and
  to the master's ``DelayLine(N - 1)`` (read, then push, as ``cosim.algorithm`` does for a
  sampled producer), with the passivity controller off and on (it never clips); the energy in
  transit equals the waves in the ring, ``dt/2 sum w^2``, to 1e-12 relative (two summation orders);
* newest-wins, late drops, ``hold`` and ``zero``: exact output sequences worked out by hand;
* Bernoulli loss count within 4 binomial standard deviations; Gilbert-Elliott mean burst
  length ``1/p_bg`` and loss rate ``p_gb/(p_gb + p_bg)`` within about 4 standard deviations;
* jittered delays stay inside the declared bounds and take every value of the range;
* the draws are those of SplitMix64 (`controllers.rng`, tested against its definition in
  ``test_rng.py``) started at ``state = seed``, jitter then loss per packet: replayed exactly;
* save/restore mid-stream (through pickle) continues bit for bit;
* bad parameters: errors naming the parameter, its value and the range;
* property (hypothesis): with the controller on, the two-direction channel energy
  ``sum (sent - received)`` never goes below ``-16 eps (sent_fwd + sent_bwd)``: the test
  ``R + e <= S* (1 + 4 eps)`` and the clipped packet's rounding let ``R`` pass ``S* <= sent`` by a
  few ulps of ``S*``, never more, and ``sent - received`` itself rounds by an ulp of ``sent``.
  With ``zero`` the channel is passive even without the controller (each packet leaves at most
  once). With the controller off and ``hold``, a search finds a negative-energy case, and a
  hand-made one is documented in ``test_hold_with_a_growing_delay_generates_energy``.
"""

from __future__ import annotations

import math
import pickle
import random
import re
import sys
from collections import deque

import pytest
from hypothesis import HealthCheck, Phase, event, find, given, settings
from hypothesis import strategies as st

from wavecosim.controllers import (NETWORK_PARAMETERS, NetworkChannel, from_waves, stored_energy,
                                   to_waves)
from wavecosim.cosim.delay_line import DelayLine
from wavecosim.parameters import ParameterError

DT = 1e-4
EPS = sys.float_info.epsilon


def run(channel, waves):
    return [channel.step(w) for w in waves]


# -- constant delay -------------------------------------------------------------------------

@pytest.mark.parametrize("case", range(40))
def test_constant_delay_equals_a_ring_buffer_and_the_delay_line_bit_for_bit(case):
    rng = random.Random(1000 + case)
    N = rng.randint(1, 60)
    width = rng.randint(1, 3)
    scale = 10.0 ** rng.uniform(-6, 6)
    w0 = tuple(rng.gauss(0, scale) for _ in range(width))
    waves = [tuple(rng.gauss(0, scale) for _ in range(width)) for _ in range(rng.randint(1, 400))]
    policy = rng.choice(("hold", "zero"))
    off = NetworkChannel(DT, N * DT, w0, {"loss_policy": policy, "seed": case})
    on = NetworkChannel(DT, N * DT, w0, {"loss_policy": policy, "passivity": "on"})
    ring = deque([w0] * N)
    lines = [DelayLine(N - 1) for _ in range(width)]
    for line, x in zip(lines, w0):
        line.fill(x)
    for w in waves:
        expected = ring.popleft()
        ring.append(w)
        from_lines = tuple(line.read() for line in lines)
        for line, x in zip(lines, w):
            line.push(x)
        got_off, got_on = off.step(w), on.step(w)
        assert got_off == expected and got_on == expected and from_lines == expected
    assert on.removed == 0.0 and on.n_clipped == 0 and on.received == off.received
    assert off.n_used == len(waves) and off.n_empty == 0 and off.n_dropped == 0
    # the energy in transit is that of the N waves in the line (SPEC 7)
    in_line = stored_energy(DT, list(ring), [])
    assert on.in_transit() == pytest.approx(in_line, rel=1e-12, abs=1e-300)


def test_the_start_counts_as_sent_before_sample_0():
    ch = NetworkChannel(DT, 3 * DT, (2.0,))
    assert ch.sent == 3 * 0.5 * DT * 4.0 and ch.in_transit() == ch.sent
    assert run(ch, [(5.0,)] * 4) == [(2.0,), (2.0,), (2.0,), (5.0,)]
    assert ch.heard == pytest.approx(0.5 * DT * (3 * 4.0 + 25.0), rel=1e-15)


# -- newest wins, late drops, loss policy ---------------------------------------------------

#: Per-packet delays (samples) for packets 0 .. 7, then repeated. With N = 2 the start fills
#: packets -2, -1 (value 9) arriving at samples 0, 1. Packet k carries 10 + k. Arrivals:
#: 0 -> 3, 1 -> 2, 2 -> 6, 3 -> 4, 4 -> 5, 5 -> 7, 6 -> 11, 7 -> 8, 8 -> 11, 9 -> 10,
#: 10 -> 14, 11 -> 12. Receiver: k=2 packet 1 (11); k=3 packet 0 is older than 1: dropped,
#: nothing new; k=4: 3 (13); k=5: 4 (14); k=6: packet 2 late, dropped; k=7: 5 (15);
#: k=8: 7 (17); k=9: nothing; k=10: 9 (19); k=11: 6 and 8 both older than 9, dropped;
#: k=12: 11 (21).
TRACE = (3, 1, 4, 1, 1, 2, 5, 1)
HOLD = [9, 9, 11, 11, 13, 14, 14, 15, 17, 17, 19, 19, 21]
ZERO = [9, 9, 11, 0, 13, 14, 0, 15, 17, 0, 19, 0, 21]


@pytest.mark.parametrize("policy, expected", [("hold", HOLD), ("zero", ZERO)])
def test_newest_packet_wins_and_late_ones_are_dropped(policy, expected):
    ch = NetworkChannel(DT, 2 * DT, (9.0,), {"loss_policy": policy, "delay_max": 5 * DT},
                        trace=TRACE)
    out = run(ch, [(10.0 + k,) for k in range(13)])
    assert [w[0] for w in out] == expected
    assert (ch.n_used, ch.n_dropped, ch.n_empty, ch.n_lost) == (9, 4, 4, 0)


def test_trace_is_clipped_to_the_declared_bounds():
    # delay_max defaults to T_d + jitter = 2 samples: the trace's 3, 4, 5 become 2
    ch = NetworkChannel(DT, 2 * DT, (9.0,), trace=TRACE)
    out = run(ch, [(10.0 + k,) for k in range(8)])
    # arrivals 0 -> 2, 1 -> 2 (1 wins, 0 dropped), 2 -> 4, 3 -> 4 (3 wins), 4 -> 5, 5 -> 7, 6 -> 8
    assert [w[0] for w in out] == [9, 9, 11, 11, 13, 14, 14, 15]


def test_hold_with_a_growing_delay_generates_energy_and_the_controller_removes_it():
    """The documented negative-energy case: a large wave, then the delay grows from 1 to 5
    samples. ``hold`` repeats the large wave four times that were never sent: the channel
    delivers 5 x 50 dt but received 50 dt, so its energy is -200 dt. The controller passes the
    first delivery (R + 50 dt <= S* = 50 dt, equality) and zeroes the four repeats."""
    waves = [(10.0,)] + [(0.0,)] * 6
    trace = (1,) + (5,) * 10
    off = NetworkChannel(DT, DT, (0.0,), {"delay_max": 5 * DT}, trace=trace)
    on = NetworkChannel(DT, DT, (0.0,), {"delay_max": 5 * DT, "passivity": "on"}, trace=trace)
    energy_off = []
    out_off, out_on = [], []
    for w in waves:
        out_off.append(off.step(w)[0])
        out_on.append(on.step(w)[0])
        energy_off.append(off.in_transit())
    assert out_off == [0, 10, 10, 10, 10, 10, 0]
    assert out_on == [0, 10, 0, 0, 0, 0, 0]
    assert energy_off[5] == pytest.approx(-200 * DT, rel=1e-12)
    assert off.generated_peak == pytest.approx(200 * DT, rel=1e-12)
    assert on.removed == pytest.approx(200 * DT, rel=1e-12) and on.n_clipped == 4
    assert on.generated_peak == pytest.approx(200 * DT, rel=1e-12)   # what the network made
    assert on.in_transit() == 0.0


def test_the_controller_scales_a_wave_to_the_energy_left():
    """N = 1, start wave 0. Packet 0 (w = 1) takes 2 samples, packet 1 (w = 2) one: both arrive
    at sample 2, packet 1 wins, packet 0 is dropped, so S* = dt/2 (1 + 4) and R = dt/2 4: dt/2
    is left. At sample 3 nothing arrives; holding 2 needs dt/2 4: the controller scales it to
    |w'| = sqrt(2 (dt/2) / dt) = 1. At sample 4 nothing is left: 0."""
    ch = NetworkChannel(DT, DT, (0.0,), {"passivity": "on", "delay_max": 5 * DT},
                        trace=(2, 1, 5))
    out = [ch.step((w,))[0] for w in (1.0, 2.0, 0.0, 0.0, 0.0)]
    assert out[:3] == [0.0, 0.0, 2.0] and out[4] == 0.0
    assert out[3] == pytest.approx(1.0, rel=1e-14)
    assert (ch.n_dropped, ch.n_clipped) == (1, 2)
    assert ch.removed == pytest.approx(0.5 * DT * (3.0 + 4.0), rel=1e-13)
    assert ch.received == pytest.approx(ch.heard, rel=1e-15)
    assert ch.heard == pytest.approx(0.5 * DT * 5.0, rel=1e-15)


# -- loss statistics ------------------------------------------------------------------------

def lost_flags(params, n, N=3):
    """Per packet, whether it was lost: constant delay, ``zero`` policy, unit waves."""
    ch = NetworkChannel(DT, N * DT, (1.0,), {"loss_policy": "zero", **params})
    out = [ch.step((1.0,))[0] for _ in range(n + N)]
    return [w == 0.0 for w in out[N:]], ch


def test_bernoulli_loss_rate_is_binomial():
    n, p = 20000, 0.05
    flags, ch = lost_flags({"loss": p, "seed": 7}, n)
    lost = sum(flags)
    # every loss shows as a zero, nothing else does (the last 3 packets are still in flight)
    assert lost <= ch.n_lost <= lost + 3
    sd = math.sqrt(n * p * (1 - p))                      # 30.8 packets
    assert abs(lost - n * p) < 4 * sd
    # reproducible with the seed, different with another
    assert lost_flags({"loss": p, "seed": 7}, n)[0] == flags
    assert lost_flags({"loss": p, "seed": 8}, n)[0] != flags


def test_gilbert_elliott_bursts_last_one_over_p_bg():
    n, p_gb, p_bg = 50000, 0.02, 0.25
    flags, _ = lost_flags({"p_gb": p_gb, "p_bg": p_bg, "seed": 3}, n)
    bursts, run_length = [], 0
    for f in flags + [False]:
        if f:
            run_length += 1
        elif run_length:
            bursts.append(run_length)
            run_length = 0
    mean = sum(bursts) / len(bursts)
    # burst lengths are geometric: mean 1/p_bg = 4, variance (1 - p_bg)/p_bg^2 = 12; with about
    # 900 bursts the mean's standard deviation is 0.115: 4 sd = 0.46
    assert abs(mean - 1 / p_bg) < 4 * math.sqrt((1 - p_bg) / p_bg ** 2 / len(bursts))
    # stationary loss rate p_gb/(p_gb + p_bg) = 0.0741; bursts make its sd about 0.0032
    assert abs(sum(flags) / n - p_gb / (p_gb + p_bg)) < 0.013


def test_the_draws_are_splitmix64_from_the_seed_in_the_documented_order():
    """The channel's generator is SplitMix64 started at ``state = seed`` (`controllers.rng`),
    and per packet it draws the jitter ``randint(-J, J)`` first, then the loss: Bernoulli
    ``random() < loss``, or one Gilbert-Elliott transition (``random() < p_gb`` when good,
    ``random() < p_bg`` when bad). Replayed here from a fresh generator of the same seed."""
    from wavecosim.controllers.rng import SplitMix64
    N, J, n = 30, 10, 2000
    for params in ({"jitter": J * DT, "loss": 0.2, "seed": 12345},
                   {"jitter": J * DT, "p_gb": 0.1, "p_bg": 0.3, "seed": 2 ** 31 - 1},
                   {"loss": 0.3, "seed": 0}):
        ch = NetworkChannel(DT, N * DT, (0.0,), params)
        g, bad, expected = SplitMix64(params["seed"]), False, []
        for k in range(n):
            delay = N + g.randint(-J, J) if "jitter" in params else N
            if "p_gb" in params:
                bad = (g.random() >= params["p_bg"]) if bad else (g.random() < params["p_gb"])
                lost = bad
            else:
                lost = g.random() < params["loss"]
            expected.append(None if lost else delay)
        got = []
        for k in range(n):
            lost_before = ch.n_lost
            ch.step((float(k),))
            flight = [t - i for t, i, _, _ in ch.in_flight() if i == k]
            got.append(None if ch.n_lost > lost_before else flight[0])
        assert got == expected
        state = ch.get_state()                    # the state is the generator's
        assert (state[3] << 32) | state[4] == g.getstate()
        assert 0 < ch.n_lost < n


def test_jittered_delays_stay_in_bounds_and_cover_them():
    N, J = 60, 30
    ch = NetworkChannel(DT, N * DT, (0.0,), {"jitter": J * DT, "seed": 11})
    delays = []
    for k in range(3000):
        ch.step((float(k),))
        delays += [t - i for t, i, _, _ in ch.in_flight() if i == k]
    assert len(delays) == 3000
    assert min(delays) == N - J and max(delays) == N + J
    assert len(set(delays)) == 2 * J + 1
    assert sum(delays) / len(delays) == pytest.approx(N, abs=4 * math.sqrt(
        ((2 * J + 1) ** 2 - 1) / 12 / len(delays)))
    # clipped to delay_min / delay_max
    ch = NetworkChannel(DT, N * DT, (0.0,), {"jitter": J * DT, "delay_min": 50 * DT,
                                             "delay_max": 70 * DT})
    delays = []
    for k in range(2000):
        ch.step((0.0,))
        delays += [t - i for t, i, _, _ in ch.in_flight() if i == k]
    assert min(delays) == 50 and max(delays) == 70


# -- congestion sawtooth (queue_fill) -------------------------------------------------------

def sawtooth(n_min, n_max, fill, count):
    """Per-packet link delays of a congestion sawtooth, written from its definition (README
    "Networks", the parameter's doc): the first packet's delay is ``delay_min``; each packet's
    exceeds the previous one's by ``fill`` samples (a fractional fill accumulates, the delay
    being the whole samples of it); when the next delay would pass ``delay_max`` the queue
    flushes and the next packet starts again at ``delay_min``. Exact arithmetic (Fraction)."""
    from fractions import Fraction
    out, queue = [], Fraction(0)
    for _ in range(count):
        if n_min + math.floor(queue) > n_max:        # would pass delay_max: flush
            queue = Fraction(0)
        out.append(n_min + math.floor(queue))
        queue += Fraction(fill)
    return out


def receiver(w0, N, delays, hidden=0):
    """What a newest-wins receiver with ``hold`` uses at each sample (SPEC 9), packet k
    carrying the value k and arriving at ``k + delays[k] - hidden``; the start's N packets of
    ``w0`` arrive at samples 0 .. N-1."""
    arrivals = {}
    for k, d in enumerate(delays):
        arrivals.setdefault(k + d - hidden, []).append(k)
    out, last, value = [], -N - 1, w0
    for t in range(len(delays)):
        newest = max(arrivals.get(t, []) + ([t - N] if t < N else []), default=None)
        if newest is not None and newest > last:
            last, value = newest, (w0 if newest < 0 else float(newest))
        out.append(value)
    return out


@pytest.mark.parametrize("fill, d_min, d_max, N, hidden", [
    (0.5, 20, 300, 60, 0),      # the README's congestion case: 2 to 30 ms around 6 ms
    (0.75, 2, 10, 4, 0),
    (3.0, 2, 10, 5, 1),         # whole-sample steps, a scheme adding one sample
])
def test_queue_fill_is_the_congestion_sawtooth_of_its_definition(fill, d_min, d_max, N, hidden):
    """Three cycles and a half of each sawtooth: every packet's delay (read from the packets
    in flight right after it is sent, plus the ``hidden`` samples outside the channel) equals
    the sequence written from the definition (`sawtooth`), and every sample's output equals a
    newest-wins receiver with ``hold`` fed those delays (`receiver`): while the queue fills
    nothing is overtaken; at each flush the packets still queued are overtaken by the first
    ones after it and dropped. For the README's case (fill 0.5 from 2 to 30 ms) the cycle is
    562 packets (56.2 ms: the README's "every 56 ms") and, away from the flushes, the link
    forwards two packets for every three samples (samples 101-400 use packets 54-253: packet
    k arrives at k + 20 + floor(k/2))."""
    ch = NetworkChannel(DT, N * DT, (-1.0,), {"queue_fill": fill, "delay_min": d_min * DT,
                                              "delay_max": d_max * DT}, hidden=hidden)
    expected = sawtooth(d_min, d_max, fill, 4 * math.ceil((d_max - d_min + 1) / fill))
    cycle = next(k for k in range(1, len(expected)) if expected[k] < expected[k - 1])
    count = round(3.5 * cycle)
    expected = expected[:count]
    delays, out = [], []
    for k in range(count):
        out.append(ch.step((float(k),))[0])
        delays += [t - i + hidden for t, i, _, _ in ch.in_flight() if i == k]
    assert delays == expected
    assert out == receiver(-1.0, N - hidden, expected, hidden)
    assert min(delays) == d_min and d_max - fill < max(delays) <= d_max
    assert ch.n_dropped > 0 and ch.n_lost == 0
    if fill == 0.5:
        assert cycle == 562
        fresh = NetworkChannel(DT, N * DT, (-1.0,), {"queue_fill": fill, "delay_min": d_min * DT,
                                                    "delay_max": d_max * DT})
        for k in range(401):            # samples 101..400: packets 54..253 arrive, no flush
            fresh.step((float(k),))
            if k == 100:
                start = fresh.n_used
        assert fresh.n_used - start == 200              # 300 samples, 200 packets forwarded


def test_network_refuses_an_empty_start_wave_naming_w0():
    """No wave at all (a packet width of 0) is refused at construction, naming ``w0``."""
    with pytest.raises(ParameterError) as err:
        NetworkChannel(DT, 3 * DT, ())
    assert err.value.parameter == "w0"
    assert str(err.value) == "network initial wave 'w0': expected at least one value"


def test_network_refuses_a_packet_of_the_wrong_width_naming_it():
    """A packet with another number of waves than ``w0`` (the channel's width) is refused,
    naming the packet's index and both widths."""
    ch = NetworkChannel(DT, 3 * DT, (0.5, -0.5))
    ch.step((1.0, 2.0))
    with pytest.raises(ValueError) as err:
        ch.step((1.0,))
    assert str(err.value) == ("network channel: packet 1 has 1 waves, expected 2 (the width "
                              "of w0)")
    with pytest.raises(ValueError, match=r"packet 1 has 3 waves, expected 2"):
        ch.step((1.0, 2.0, 3.0))


@pytest.mark.xfail(strict=True, reason="NetworkChannel.step receives (pops the arrival, counts "
                   "it used and its energy received) before it checks the packet's width, so a "
                   "refused step changes the channel's state and energies")
def test_a_refused_packet_leaves_the_channel_as_it_was():
    """A refused step changes nothing: the state after it equals the state before, and the
    same sample stepped again with a packet of the right width gives what it would have."""
    a = NetworkChannel(DT, 3 * DT, (0.5, -0.5))
    b = NetworkChannel(DT, 3 * DT, (0.5, -0.5))
    for ch in (a, b):
        ch.step((1.0, 2.0))
    before = a.get_state()
    with pytest.raises(ValueError):
        a.step((1.0,))
    assert a.get_state() == before
    assert [a.step((3.0, 4.0)) for _ in range(4)] == [b.step((3.0, 4.0)) for _ in range(4)]
    assert a.received == b.received and a.n_used == b.n_used


# -- state ----------------------------------------------------------------------------------

@pytest.mark.parametrize("params", [
    {"jitter": 20 * DT, "p_gb": 0.05, "p_bg": 0.3, "passivity": "on", "seed": 5},
    {"jitter": 10 * DT, "loss": 0.1, "loss_policy": "zero", "seed": 6},
])
def test_state_save_restore_continues_bit_for_bit(params):
    rng = random.Random(2)
    waves = [(rng.gauss(0, 3), rng.gauss(0, 1)) for _ in range(1200)]
    a = NetworkChannel(DT, 30 * DT, (0.5, -0.5), params)
    run(a, waves[:500])
    saved = pickle.loads(pickle.dumps(a.get_state()))
    rest_a = run(a, waves[500:])
    b = NetworkChannel(DT, 30 * DT, (0.5, -0.5), {**params, "seed": 999})  # other seed: restored
    b.set_state(saved)
    rest_b = run(b, waves[500:])
    assert rest_a == rest_b and a.get_state() == b.get_state()
    assert a.n_lost > 0 and a.n_dropped > 0


# -- parameters -----------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, name, words", [
    ({"params": {"jitter": -1e-4}}, "jitter", ["-0.0001", "0 <= jitter <= 10"]),
    ({"params": {"loss": 1.5}}, "loss", ["1.5", "0 <= loss <= 1"]),
    ({"params": {"p_bg": 0.0}}, "p_bg", ["0", "0 < p_bg <= 1"]),
    ({"params": {"loss_policy": "keep"}}, "loss_policy", ["'keep'", "one of 'hold', 'zero'"]),
    ({"params": {"passivity": True}}, "passivity", ["True", "one of 'on', 'off'"]),
    ({"params": {"jitter": 1.5e-4}}, "jitter", ["0.00015", "whole number", "1.5"]),
    ({"params": {"delay_max": 2e-4}}, "delay_max", ["0.0002", "delay_min <= T_d <= delay_max"]),
    ({"params": {"delay_min": 4e-4}}, "delay_min", ["0.0004", "delay_min <= T_d <= delay_max"]),
    ({"params": {"loss": 0.1, "p_gb": 0.1}}, "loss", ["0.1", "not both"]),
    ({"params": {"seed": -1}}, "seed", ["-1", "0 <= seed"]),
    ({"params": {"jiter": 1e-4}}, "jiter", ["closest: jitter"]),
    ({"T_d": 0.0}, "T_d", ["= 0 s", "at least 1 sample"]),
    ({"T_d": 2e-4, "hidden": 2}, "T_d", ["= 0.0002 s", "at least 3 sample", "scheme adds 2"]),
    ({"params": {"delay_min": 1e-4}, "hidden": 1}, "delay_min", ["0.0001", "at least 2 sample"]),
    ({"trace": (1, 0)}, "trace", ["samples >= 1", "0"]),
    ({"trace": (1,), "params": {"jitter": 1e-4}}, "jitter", ["expected 0 with a delay trace"]),
])
def test_bad_parameters_are_refused_by_name(kwargs, name, words):
    kw = {"T_d": 3e-4, **kwargs}
    with pytest.raises(ParameterError) as err:
        NetworkChannel(DT, kw.pop("T_d"), (0.0,), kw.pop("params", None), **kw)
    assert err.value.parameter == name
    for w in words:
        assert w in str(err.value), str(err.value)


def test_every_parameter_is_declared_with_unit_doc_and_range():
    assert set(NETWORK_PARAMETERS.names()) >= {"jitter", "loss", "loss_policy", "passivity",
                                               "seed", "p_gb", "p_bg", "delay_min", "delay_max"}
    for p in NETWORK_PARAMETERS:
        assert p.doc and p.range_text()
    assert NETWORK_PARAMETERS["jitter"].unit == "s"


# -- passivity property ---------------------------------------------------------------------

def network(draw_trace, loss_model):
    return st.fixed_dictionaries({
        "trace": draw_trace,
        "loss_model": loss_model,
        "loss": st.floats(0.0, 0.6),
        "p_gb": st.floats(0.01, 0.5),
        "p_bg": st.floats(0.05, 1.0),
        "seed": st.integers(0, 2 ** 31 - 1),
    })


def direction_params(d, policy, passivity):
    p = {"loss_policy": policy, "passivity": passivity, "seed": d["seed"], "delay_max": 12 * DT}
    if d["loss_model"] == "bernoulli":
        p["loss"] = d["loss"]
    elif d["loss_model"] == "gilbert_elliott":
        p["p_gb"], p["p_bg"] = d["p_gb"], d["p_bg"]
    return p


traces = st.lists(st.integers(1, 12), min_size=1, max_size=30)
loss_models = st.sampled_from(("none", "bernoulli", "gilbert_elliott"))
port = st.tuples(st.floats(-10, 10), st.floats(-100, 100))     # (velocity, force) per sample

CASES = st.fixed_dictionaries({
    "N": st.integers(1, 8),
    "b": st.floats(-1.0, 3.0).map(lambda e: 10.0 ** e),         # wave impedance 0.1 .. 1000
    "policy": st.sampled_from(("hold", "zero")),
    "forward": network(traces, loss_models),
    "backward": network(traces, loss_models),
    "port1": st.lists(port, min_size=20, max_size=80),          # C#1: q_v_dot, tau_v2
    "port2": st.lists(port, min_size=80, max_size=80),          # C#2: q2d_dot, tau_2
    "start": port,
})


def simulate(case, passivity):
    """Both directions of the link between the two wave ports, open loop: C#1 sends
    ``u = (b xd1 + F1)/sqrt(2b)``, C#2 sends ``v = (b xd2 - F2)/sqrt(2b)`` (eqs. 5, 6) from the
    drawn port signals. Returns per sample the wave-domain channel energy, its tolerance, and
    the energy from the port powers (SPEC 7), plus the two channels."""
    b, N = case["b"], case["N"]
    xd0, F0 = case["start"]
    u0 = to_waves(b, [xd0], [F0])[0]
    v0 = to_waves(b, [xd0], [-F0])[1]                  # the static start: v0 = -u0 at rest
    fwd = NetworkChannel(DT, N * DT, u0, direction_params(case["forward"], case["policy"],
                                                          passivity),
                         trace=case["forward"]["trace"])
    bwd = NetworkChannel(DT, N * DT, v0, direction_params(case["backward"], case["policy"],
                                                          passivity),
                         trace=case["backward"]["trace"])
    E_port = fwd.sent + bwd.sent                        # energy stored at the start
    rows = []
    for (xd1, F1), (xd2, F2) in zip(case["port1"], case["port2"]):
        u = to_waves(b, [xd1], [F1])[0]
        v = to_waves(b, [xd2], [F2])[1]
        v_recv = bwd.step(v)
        u_recv = fwd.step(u)
        # port powers F . xd at C#1 (in) and C#2 (out), from the waves each port sees
        x1, f1 = from_waves(b, u, v_recv)
        x2, f2 = from_waves(b, u_recv, v)
        E_port += DT * (f1[0] * x1[0] - f2[0] * x2[0])
        E = fwd.in_transit() + bwd.in_transit()
        rows.append((E, 16 * EPS * (fwd.sent + bwd.sent), E_port))
    return rows, fwd, bwd


PROPERTY = settings(derandomize=True, database=None, max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@PROPERTY
@given(CASES)
def test_with_the_controller_the_channel_energy_never_goes_negative(case):
    # about 60 of the 150 draws make the controller clip (nearly every 'hold' draw); see the
    # events with --hypothesis-show-statistics
    rows, fwd, bwd = simulate(case, "on")
    event("controller clipped" if fwd.removed + bwd.removed > 0 else "controller idle")
    for E, tol, E_port in rows:
        assert E >= -tol
        # the port powers give the same energy (wave power identity, to rounding of the
        # products: forces up to 100 and waves up to sqrt(b) 10 + 100/sqrt(b))
        assert E_port == pytest.approx(E, abs=1e-9 * (1 + fwd.sent + bwd.sent))
    assert fwd.received <= fwd.heard * (1 + 8 * EPS) and bwd.received <= bwd.heard * (1 + 8 * EPS)


@PROPERTY
@given(CASES.filter(lambda c: c["policy"] == "zero"))
def test_with_zero_the_channel_is_passive_even_without_the_controller(case):
    # every packet leaves at most once and a zero wave carries nothing: received <= sent
    rows, _, _ = simulate(case, "off")
    assert all(E >= -tol for E, tol, _ in rows)


def test_without_the_controller_a_search_finds_negative_energy():
    def generates(case):
        return min(E + tol for E, tol, _ in simulate(case, "off")[0]) < 0.0

    # no shrinking: the first case found is enough, and shrinking 80-sample runs is slow
    case = find(CASES, generates, settings=settings(derandomize=True, database=None,
                                                    max_examples=500, deadline=None,
                                                    phases=[Phase.generate]))
    rows, fwd, bwd = simulate(case, "off")
    assert case["policy"] == "hold"
    assert min(E for E, _, _ in rows) < 0.0
    assert max(fwd.generated_peak, bwd.generated_peak) > 0.0
    # the same case with the controller stays passive, by removing energy
    rows_on, fwd_on, bwd_on = simulate(case, "on")
    assert min(E + tol for E, tol, _ in rows_on) >= 0.0
    assert fwd_on.removed + bwd_on.removed > 0.0


@pytest.mark.parametrize("slot, value, words", [
    (2, 0.5, "bad = 0.5: expected a whole number in [0, 1]"),
    (0, -1, "k = -1: expected a whole number in [0, "),
    ("arrival@1", 10 ** 6, "arrival@1 = 1000000: expected a whole number in ["),
    ("index@1", 10 ** 6, "index@1 = 1000000: expected a whole number in ["),
    ("in_flight", 10 ** 6, "in_flight = 1000000: expected a whole number in [0, 40]"),
])
def test_a_state_the_channel_cannot_be_in_is_refused_naming_the_slot(slot, value, words):
    """set_state refuses a non-whole or out-of-range integer entry (a packet that would arrive
    outside the next `capacity` samples, or sent after the sample it is restored at), naming
    the slot, and leaves the channel as it was."""
    ch = NetworkChannel(DT, 30 * DT, (0.5, -0.5), {"jitter": 10 * DT, "loss": 0.1, "seed": 4})
    run(ch, [(0.1 * k, 1.0) for k in range(200)])
    assert ch.capacity == 40
    good = ch.get_state()
    broken = list(good)
    at = {"arrival@1": 18 + 2, "index@1": 18 + 2 + 40, "in_flight": 17 + 2}.get(slot, slot)
    broken[at] = value
    with pytest.raises(ValueError, match=re.escape(f"network: not a state of this channel "
                                                   f"({words}")):
        ch.set_state(broken)
    assert ch.get_state() == good
    with pytest.raises(ValueError, match=r"\(3 values, expected 220\)"):
        ch.set_state(good[:3])
