"""Where the signals of a run live: the slots of the signal vector that the derived signals and
the observers read (the algorithm's probes first, then the derived signals' outputs), resolved
to indices once, at set-up, so that the hot loop only copies slices."""

from __future__ import annotations

import operator
from collections.abc import Mapping, Sequence

from .errors import ConfigurationError, closest_hint

__all__ = ["SignalPlan", "gather", "compile_probes"]


def gather(indices: list[int]):
    """A fast ``values -> [values[i] for i in indices]`` (a slice when they are consecutive)."""
    if not indices:
        return lambda values: ()
    first = indices[0]
    if indices == list(range(first, first + len(indices))):
        stop = first + len(indices)
        return lambda values: values[first:stop]
    if len(indices) == 1:
        return lambda values: (values[first],)
    return operator.itemgetter(*indices)


class SignalPlan:
    """Slots of the signal vector that derived signals and observers read.

    Component outputs that someone reads take the low slots (the algorithm's probes),
    component by component in output order so that each component's are one slice; the
    outputs of the derived signals follow, each one's consecutive (written as one slice).

    Attributes
    ----------
    probes : list of (str, str)
        (component, output) of slot i.
    derived : list of (DerivedSignal, gather, int, int)
        Each derived signal with the gather of its inputs, its first slot and its count.
    observers : list of (Observer, gather)
    derived_slots, observer_slots : list of list of int
        The slots each derived signal / observer reads (what the gathers gather).
    size : int
        Length of the signal vector.
    fresh_at_stop : list of bool
        Per slot: whether its value at the stop time (the sample after the last step) is a
        new one: a continuous component's output (at t_n), or a derived signal reading one;
        a sampled component's is its last sample, held (and so is a derived signal reading
        only held values).
    """

    def __init__(self, components: Sequence, names: Mapping, derived: Sequence, observers: Sequence):
        self.probes: list[tuple[str, str]] = []
        self._index: dict[str, int] = {}
        self._names = names
        self._outputs = {f"{c.name}.{var}": (c.name, var) for c in components for var in c.outputs}
        self._types = {f"{c.name}.{var}": c.variable_type(var) for c in components
                       for var in c.types}
        self._derived_names = [n for d in derived for n in d.names]
        wanted = {name for reader in (*derived, *observers)
                  for name in reader.signals if name in self._outputs}
        for name in self._outputs:               # components in stepping order, outputs in order
            if name in wanted:
                self._resolve(name, "")
        self.size = len(self.probes)
        self.derived_slots: list[list[int]] = []
        self.derived = [self._plan_derived(d) for d in derived]
        self.observer_slots = [[self._resolve(name, repr(o)) for name in o.signals]
                               for o in observers]
        timing = {c.name: c.timing for c in components}
        fresh = [timing[comp] == "continuous" for comp, _ in self.probes]
        for (_, _, first, count), reads in zip(self.derived, self.derived_slots):
            fresh += [any(fresh[i] for i in reads)] * count
        self.fresh_at_stop = fresh
        self.observers = [(o, gather(slots)) for o, slots in zip(observers, self.observer_slots)]

    def _resolve(self, name: str, reader: str) -> int:
        """Slot of `name` (a component output becomes a probe when first read)."""
        index = self._index
        if name in index:
            return index[name]
        if name in self._outputs:
            vtype = self._types.get(name)
            if vtype is not None and not vtype.numeric:
                raise ConfigurationError(
                    f"{reader or 'a recorder'} reads {name!r}, a {vtype.name}: observers and "
                    f"derived signals read numbers (floats, integers, booleans); a recorder "
                    f"records it as it is")
            index[name] = len(self.probes)
            self.probes.append(self._outputs[name])
            return index[name]
        raise ConfigurationError(
            f"{reader} reads unknown signal {name!r}"
            + closest_hint(name, [*self._outputs, *self._derived_names]))

    def _plan_derived(self, d) -> tuple[object, object, int, int]:
        """Resolve what `d` reads, then give its new names consecutive slots."""
        # Reading before defining: a derived signal sees only earlier ones.
        reads = [self._resolve(name, repr(d)) for name in d.signals]
        self.derived_slots.append(reads)
        first = self.size
        for name in d.names:
            # A dotted name is fine unless it could be read as "component.variable".
            if name in self._index or name in self._outputs or name.split(".", 1)[0] in self._names:
                raise ConfigurationError(
                    f"{d!r}: derived signal name {name!r} must be new and must not start "
                    f"with a component name and a dot")
            self._index[name] = self.size
            self.size += 1
        return d, gather(reads), first, self.size - first


def compile_probes(probes: list[tuple[int, int]]):
    """``capture(sample, out)`` writing ``out[index]`` to ``sample[slot]`` for every probe, as
    one slice assignment when the slots are consecutive (the execution numbers them so)."""
    if not probes:
        return None
    indices = [i for i, _ in probes]
    slots = [s for _, s in probes]
    first = slots[0]
    if slots == list(range(first, first + len(slots))):
        stop = first + len(slots)
        if len(indices) == 1:
            only = indices[0]

            def capture(sample, out):
                sample[first] = out[only]
        else:
            get = operator.itemgetter(*indices)

            def capture(sample, out):
                sample[first:stop] = get(out)
        return capture

    def capture(sample, out):
        for index, slot in probes:
            sample[slot] = out[index]
    return capture
