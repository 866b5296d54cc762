"""Imperfect networks in a scenario (SPEC 9): the delayed connections of the link go through
network components (`fmus.network_block`, one per direction) when a network parameter asks
for it, and the result gains the network's monitors.

Every delayed connection of a scenario crosses the link between the two computers (the wave
channel; law (3)'s joint signals and torques). They are grouped by (sender, receiver): each
group becomes one network component ``net_<sender>_<receiver>`` that sends the group's signals
as one packet per sample, stepped just before the receiver. The connections into and out of it
carry the steps the stepping scheme adds on them anyway (the latency rule, `cosim.latency`: one
step out of a sampled component that has not stepped yet), declared as their delays, and the
block is told their sum (``latency_added``), which it holds every packet less: the link keeps
exactly ``T_d`` (and with a constant delay, no loss and the passivity controller off, the run
equals the one without network components bit for bit).

The directions draw from their own generators, seeded ``seed``, ``seed + 1``... in the order
the groups are laid (C#1 -> C#2 before C#2 -> C#1 for the wave loop).

Without any network parameter the scenario keeps its plain delayed connections (the master's
delay lines): nothing changes.
"""

from __future__ import annotations

from typing import Any, Mapping

from ....controllers.network import NETWORK_PARAMETERS
from ....fmus.block import LINK_PARAMETERS
from ....fmus.network_block import read_delay_trace
from ....parameters import ParameterError
from ...connection import Connection
from ...errors import ConfigurationError
from ...latency import canonical_algorithm, effective_latency, newest_lag
from ...observers import DerivedSignal

__all__ = ["NETWORK_NAMES", "network_requested", "check_network_parameters", "wire_network",
           "refuse_linearization"]

#: The parameters that describe the network (any one of them off its default asks for it).
NETWORK_NAMES = NETWORK_PARAMETERS.names() + ("delay_trace",)


def network_requested(p: Mapping[str, Any]) -> bool:
    """Whether a resolved parameter dict puts network components on the link."""
    return any(p[name] != _default(name) for name in NETWORK_NAMES)


def check_network_parameters(overrides: Mapping[str, Any]) -> None:
    """Refuse what the wiring sets itself (``latency_added``; its default is let through: a
    whole parameter dict of an earlier run carries it)."""
    if overrides.get("latency_added", 0) != 0:
        raise ParameterError(
            f"scenario parameter 'latency_added' = {overrides['latency_added']!r}: set by the "
            "wiring of each network component (the steps the stepping scheme adds), not by hand",
            parameter="latency_added", value=overrides["latency_added"], owner="scenario")


def refuse_linearization(p: Mapping[str, Any]) -> None:
    """The linearization has no network: raise ConfigurationError when ``p`` asks for one."""
    if network_requested(p):
        given = ", ".join(f"{n} = {p[n]!r}" for n in NETWORK_NAMES
                          if p[n] != _default(n))
        raise ConfigurationError(
            f"linearization: the network ({given}) is not part of the linearized loop (random "
            "per-packet delays and losses, and the passivity controller, are neither linear nor "
            "time-invariant); linearize the scenario without network parameters, and judge the "
            "network by runs (wavecosim run / sweep)")


def _default(name: str):
    return (NETWORK_PARAMETERS[name].default if name in NETWORK_PARAMETERS
            else LINK_PARAMETERS[name].default)


def _check_link(p: Mapping[str, Any], kind: str) -> None:
    given = [n for n in NETWORK_NAMES if p[n] != _default(n)]
    if p["T_d"] == 0 or (kind == "reference" and p["placement"] == "none"):
        raise ParameterError(
            f"network parameter '{given[0]}' = {p[given[0]]!r}: this scenario has no link "
            f"between the computers (T_d = {p['T_d']:g} s, placement {p['placement']!r}); a "
            "network needs T_d > 0 and, for law (3), a placement other than 'none'",
            parameter=given[0], value=p[given[0]], owner="scenario")
    if p["delay_trace"]:
        read_delay_trace(p["delay_trace"], p["dt"])    # refused before any component is made
    if kind == "reference" and p["passivity"] == "on":
        raise ParameterError(
            "network parameter 'passivity' = 'on': the passivity controller acts on wave "
            "variables; law (3) sends joint angles, rates and torques, whose squares are no "
            "energy (use it with the wave-variable scenarios)", parameter="passivity",
            value="on", owner="scenario")


def _groups(connections, local=()) -> tuple[dict[tuple[str, str], list[Connection]],
                                            list[Connection]]:
    """The delayed connections by (sender, receiver), in the order they come, and the rest
    (with ``local``: delayed connections within one computer, which no network carries)."""
    groups: dict[tuple[str, str], list[Connection]] = {}
    kept = []
    for c in connections:
        if c.delay > 0 and c not in local:
            groups.setdefault((c.source_parts[0], c.target_parts[0]), []).append(c)
        else:
            kept.append(c)
    return groups, kept


def _added(order: list[str], timing: Mapping[str, str], sender: str, name: str, receiver: str,
           algorithm: str) -> tuple[int, int]:
    """Steps the scheme adds on ``sender -> name`` and ``name -> receiver`` (both undelayed)."""
    at = order.index(name)
    into = effective_latency(0, newest_lag(timing[sender], order.index(sender) < at, algorithm))
    out = effective_latency(0, newest_lag("sampled", at < order.index(receiver), algorithm))
    return into, out


def wire_network(wiring, make, p: Mapping[str, Any], comps: list, kind: str) -> list:
    """Put network components on the delayed connections of ``wiring`` (``comps`` in stepping
    order, changed in place) when ``p`` asks for a network; return the derived signals (the
    totals ``E_removed``, ``E_generated``, ``n_lost``), none otherwise."""
    if not network_requested(p):
        return []
    _check_link(p, kind)
    groups, kept = _groups(wiring.connections, getattr(wiring, "local", ()))
    order = [c.name for c in comps]
    for sender, receiver in groups:
        order.insert(order.index(receiver), f"net_{sender}_{receiver}")
    timing = {c.name: c.timing for c in comps}
    algorithm = canonical_algorithm(p["algorithm"])
    names = []
    for (sender, receiver), links in groups.items():
        name = f"net_{sender}_{receiver}"
        into, out = _added(order, timing, sender, name, receiver, algorithm)
        # each direction draws from its own generator: the seed, then the next ones
        seed = (p["seed"] + len(names)) % (NETWORK_PARAMETERS["seed"].high + 1)
        comps.insert([c.name for c in comps].index(receiver),
                     make["network"](name, {**p, "latency_added": into + out, "seed": int(seed)},
                                     len(links)))
        for i, c in enumerate(links):       # the added steps declared as the delays
            kept.append(Connection(c.source, f"{name}.u[{i + 1}]", into * p["dt"]))
            kept.append(Connection(f"{name}.y[{i + 1}]", c.target, out * p["dt"]))
        names.append(name)
    wiring.connections[:] = kept
    totals = []
    for monitor in ("E_removed", "E_generated", "n_lost"):
        for name in names:
            wiring.columns[f"{name}.{monitor}"] = f"{name}.{monitor}"
        wiring.columns[monitor] = monitor
        totals.append(DerivedSignal.from_function(
            [monitor], [f"{n}.{monitor}" for n in names], block=_column_sum))
    return totals


def _column_sum(columns):
    """``sum`` of each row, added in the same order from the same 0 (a block's totals)."""
    total = 0.0 + columns[:, 0]
    for j in range(1, columns.shape[1]):
        total = total + columns[:, j]
    return (total,)


# -- the network scenarios -------------------------------------------------------------------

#: (stem, title, values) of the networks the scenarios put on a 6 ms link.
NETWORKS = (
    ("jitter", "per-packet delay 3-9 ms (uniform)", {"jitter": 0.003}),
    ("loss5", "5 % of the packets lost at random", {"loss": 0.05}),
    ("burst", "bursty loss: Gilbert-Elliott, 1 % good -> bad, 10 % bad -> good (9 % lost in "
              "bursts of 10 on average)", {"p_gb": 0.01, "p_bg": 0.1}),
)
#: The congestion that drives a wave loop unstable without the passivity controller: the
#: queue fills at half a sample per packet from 2 to 30 ms, then flushes (a 56 ms sawtooth).
QUEUE = {"queue_fill": 0.5, "delay_min": 0.002, "delay_max": 0.03}
#: The wave design it destabilizes: Fig. 10's (Section V, M_v = 1, B = 40, b = 10) with a ten
#: times stiffer C#2 (K = 10000), on an arm in the horizontal plane (g0 = 0, SCARA-like: no
#: static gravity torque for the waves to carry, whose clipping by the controller would make
#: the arm drift). Its lightly damped mode grows at 8.8 Hz, half the sawtooth's 17.8 Hz: a
#: parametric resonance (found by `benchmarks/network_unstable_search.py`; README "Networks").
UNSTABLE_DESIGN = {"g0": 0.0, "design": "V", "M_v": 1.0, "K": 10000.0, "B": 40.0, "b": 10.0}
_PAPER = ("Not in the paper (its refs [7], [10]): wave variables are passive for a constant "
          "delay only; jitter, loss and reordering can make the channel generate energy, which "
          "the passivity controller of SPEC 9 removes.")


def network_scenarios() -> list[dict]:
    """The network scenarios, as keyword arguments of `scenarios.Scenario` (fresh dicts):
    Section VI on each network with hold or zero and the controller off or on; law (3) on C#1
    on the same networks (hold), at 6 ms and at 2 ms (where it converges with a constant
    delay); the congestion case that diverges without the controller and converges with it."""
    out = []
    for stem, title, values in NETWORKS:
        for policy in ("hold", "zero"):
            for pc in ("off", "on"):
                out.append({"name": f"network-VI-{stem}-{policy}-pc-{pc}", "kind": "wave",
                            "title": f"Section VI, T_d = 6 ms: {title}; {policy} on loss, "
                                     f"passivity controller {pc}",
                            "values": {"design": "VI", "stop": 1.0, **values,
                                       "loss_policy": policy, "passivity": pc}})
    for stem, title, values in NETWORKS:
        for T_d, scale in ((0.006, 1.0), (0.002, 1.0 / 3.0)):
            net = {k: (v * scale if k == "jitter" else v) for k, v in values.items()}
            span = (f"per-packet delay {1e3 * (T_d - net['jitter']):g}-"
                    f"{1e3 * (T_d + net['jitter']):g} ms" if "jitter" in net else title)
            out.append({"name": f"network-law3-{1e3 * T_d:g}ms-{stem}", "kind": "reference",
                        "title": f"law (3) on C#1, T_d = {1e3 * T_d:g} ms: {span}; hold on loss",
                        "values": {"placement": "law_on_c1", "T_d": T_d, "stop": 1.0, **net}})
    for pc in ("off", "on"):
        out.append({"name": f"network-unstable-queue-V-pc-{pc}", "kind": "wave",
                    "title": f"Section V in the horizontal plane (g0 = 0; M_v = 1, K = 10000, "
                             f"B = 40): congestion sawtooth 2-30 ms around T_d = 6 ms, hold; "
                             f"passivity controller {pc}",
                    "values": {**UNSTABLE_DESIGN, **QUEUE, "stop": 6.0, "verdict_window": 2.0,
                               "passivity": pc}})
    for s in out:
        s.update(figures=(), paper=_PAPER)
    return out
