"""The exact latency rule: which producer sample each connection delivers, per scheme.

Time grid
---------
Step k advances every component from t_k to t_k+1, with t_k = start + k*h; the
loop counter k is an int, time is never accumulated.

Samples
-------
Every output value carries a sample index:

* a ``"sampled"`` component's outputs after its step k are sample k (computed
  from the inputs at t_k, held over [t_k, t_k+1)); its initial outputs (after
  `setup`, before any step) are sample -1;
* a ``"continuous"`` component's outputs after its step k are sample k+1 (the
  values at t_k+1, FMI's meaning); its initial outputs are sample 0.

Samples older than a producer's initial output are that initial output: delay
lines start filled with it.

Connections
-----------
A connection with delay D steps delivers to the consumer's step k the
producer's sample k - D. When that sample does not exist yet at the moment the
consumer's inputs are set (possible only for D = 0), the consumer gets the
newest sample that exists: the connection's *effective latency* L is then
larger than D. Writing n(k) = k - a for the newest sample available,

    L = max(D, a)

where the lag a depends on the scheme:

* Gauss-Seidel (``"gauss-seidel"``, alias ``"sequential"``): components step one
  after another in the system's order, and each one's inputs are set just
  before it steps. A producer stepped earlier in the order has done its step k:
  a = 0 if sampled, a = -1 if continuous. A producer stepped later (or the
  consumer itself) has done step k-1 only: a = 1 if sampled, 0 if continuous.
* Jacobi (``"jacobi"``, alias ``"parallel"``): all inputs of all components are
  set from the values available at the start of macro step k (after all steps
  k-1), then all components step: a = 1 if sampled, 0 if continuous.

So L = D except for D = 0 from a sampled producer under Jacobi or under
Gauss-Seidel with the producer not before the consumer, where L = 1. Such a
hidden step of delay is computed once at set-up, reported by
`Execution.latencies` and `Result.latencies`, and warned about.

`cosim.algorithm` carries out this rule; the SSP export (`cosim.ssp`) uses it to
give other engines the delays that reproduce it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .component import CONTINUOUS, SAMPLED, Component
from .connection import Connection
from .errors import ConfigurationError, closest_hint

__all__ = [
    "GAUSS_SEIDEL",
    "JACOBI",
    "canonical_algorithm",
    "newest_lag",
    "effective_latency",
    "Link",
    "plan_links",
]

GAUSS_SEIDEL = "gauss-seidel"
JACOBI = "jacobi"
_ALIASES = {
    "gauss-seidel": GAUSS_SEIDEL,
    "sequential": GAUSS_SEIDEL,
    "jacobi": JACOBI,
    "parallel": JACOBI,
}


def canonical_algorithm(name: str) -> str:
    """Return ``"gauss-seidel"`` or ``"jacobi"`` for `name` or one of its aliases.

    Raises
    ------
    ConfigurationError
        For any other name, offering the closest valid ones.
    """
    try:
        return _ALIASES[name]
    except (KeyError, TypeError):
        raise ConfigurationError(
            f"system: unknown algorithm {name!r}" + closest_hint(str(name), _ALIASES)
        ) from None


def newest_lag(producer_timing: str, producer_first: bool, algorithm: str) -> int:
    """Lag a of the newest producer sample available when the consumer's step k starts.

    The newest available sample is k - a.

    Parameters
    ----------
    producer_timing : {"sampled", "continuous"}
    producer_first : bool
        Whether the producer steps strictly before the consumer (Gauss-Seidel).
    algorithm : {"gauss-seidel", "jacobi"}
    """
    stepped_this_k = algorithm == GAUSS_SEIDEL and producer_first
    if producer_timing == SAMPLED:
        return 0 if stepped_this_k else 1
    if producer_timing == CONTINUOUS:
        return -1 if stepped_this_k else 0
    raise ConfigurationError(f"unknown timing {producer_timing!r}")


def effective_latency(delay_steps: int, lag: int) -> int:
    """Effective latency L = max(D, a) in steps (see module docstring)."""
    return max(delay_steps, lag)


@dataclass(frozen=True)
class Link:
    """A connection resolved to indices, with its latency.

    Attributes
    ----------
    connection : Connection
    producer, output : int
        Index of the producer in the stepping order, and of its output.
    consumer, input : int
        Index of the consumer in the stepping order, and of its input.
    delay_steps : int
        The requested delay D.
    latency : int
        The effective latency L.
    back : int
        How many places behind the newest pushed value the consumer reads (L - a).
    """

    connection: Connection
    producer: int
    output: int
    consumer: int
    input: int
    delay_steps: int
    latency: int
    back: int


def plan_links(
    components: Sequence[Component], connections: Sequence[Connection], step: float, algorithm: str
) -> list[Link]:
    """Resolve connections to indices and compute each one's effective latency.

    Parameters
    ----------
    components : sequence of Component
        In stepping order.
    connections : sequence of Connection
        Already validated against `components`.
    step : float
        Communication step h, s.
    algorithm : str
        Scheme name or alias.
    """
    algorithm = canonical_algorithm(algorithm)
    position = {c.name: i for i, c in enumerate(components)}
    links = []
    for connection in connections:
        src_name, src_var = connection.source_parts
        dst_name, dst_var = connection.target_parts
        p, c = position[src_name], position[dst_name]
        producer = components[p]
        delay = connection.delay_steps(step)
        lag = newest_lag(producer.timing, p < c, algorithm)
        latency = effective_latency(delay, lag)
        links.append(Link(
            connection=connection,
            producer=p,
            output=producer.outputs.index(src_var),
            consumer=c,
            input=components[c].inputs.index(dst_var),
            delay_steps=delay,
            latency=latency,
            back=latency - lag,
        ))
    return links
