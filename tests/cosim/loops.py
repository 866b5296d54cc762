"""Comparisons of two runs of one system (the compiled loop against the Python loop): the
same result bit for bit, the same saved state."""

from __future__ import annotations

import numpy as np

from wavecosim.cosim.execution import Execution

__all__ = ["assert_same_run", "assert_same_state"]


def assert_same_run(a, b) -> None:
    assert (a.status, a.message, a.steps, a.t_end, a.columns) == \
        (b.status, b.message, b.steps, b.t_end, b.columns)
    assert a.data.shape == b.data.shape
    assert np.array_equal(a.data, b.data, equal_nan=True)


def assert_same_state(x: Execution, y: Execution) -> None:
    """Two executions' saved states equal: components (serialized FMU states), last outputs,
    delay lines, probe sample, derived signals, observers (the recorder's rows too)."""
    s, t = x.save(), y.save()
    assert s.step == t.step and s.ended == t.ended
    assert s.algorithm["components"] == t.algorithm["components"]
    for key in ("outputs", "lines", "sample"):
        assert _same(s.algorithm[key], t.algorithm[key]), key
    assert s.derived == t.derived
    for a, b in zip(s.observers, t.observers):
        if isinstance(a, tuple) and len(a) == 2 and isinstance(a[1], np.ndarray):
            assert a[0] == b[0] and np.array_equal(a[1], b[1], equal_nan=True)
        else:
            assert a == b


def _same(a, b) -> bool:
    """Nested tuples of floats equal, NaN equal to NaN (a NaN output stops a run)."""
    if isinstance(a, (tuple, list)):
        return isinstance(b, (tuple, list)) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, float) and isinstance(b, float) and a != a and b != b:
        return True
    return a == b and type(a) is type(b)
