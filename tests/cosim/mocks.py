"""Tiny mock components (and a derived signal) whose outputs are known exactly, for master
semantics tests."""

from __future__ import annotations

from wavecosim.cosim.component import Component
from wavecosim.cosim.observers import DerivedSignal


class Counter(Component):
    """Sampled, no inputs: after step k, y = k; initial output -1.0."""

    def __init__(self, name: str = "counter"):
        super().__init__(name, outputs=("y",), timing="sampled")
        self.terminated = 0
        self._y = [-1.0]

    def setup(self, start_time, step):
        self._k = 0
        self._y = [-1.0]

    def set_inputs(self, values):
        raise AssertionError("Counter has no inputs")

    def do_step(self, t, h):
        self._y = [float(self._k)]
        self._k += 1

    def get_outputs(self):
        return self._y

    def get_state(self):
        return (self._k, self._y[0])

    def set_state(self, state):
        self._k, y = state
        self._y = [y]

    def terminate(self):
        self.terminated += 1


class ContinuousCounter(Counter):
    """Continuous, no inputs: after step k, y = k + 1 (the value at t_k+1); initial 0.0."""

    def __init__(self, name: str = "ccounter"):
        Component.__init__(self, name, outputs=("y",), timing="continuous")
        self.terminated = 0

    def setup(self, start_time, step):
        self._k = 0
        self._y = [0.0]

    def do_step(self, t, h):
        self._k += 1
        self._y = [float(self._k)]


class Identity(Component):
    """Sampled: y = u (the input set for this step); input u with start value 0.0."""

    def __init__(self, name: str = "id", timing: str = "sampled"):
        super().__init__(name, inputs=("u",), outputs=("y",), timing=timing, input_start={"u": 0.0})
        self.terminated = 0
        self.calls = {"set_inputs": 0, "do_step": 0, "get_outputs": 0}

    def setup(self, start_time, step):
        self._u = 0.0
        self._y = [0.0]

    def set_inputs(self, values):
        self.calls["set_inputs"] += 1
        self._u = values[0]

    def do_step(self, t, h):
        self.calls["do_step"] += 1
        self._y = [self._u]

    def get_outputs(self):
        self.calls["get_outputs"] += 1
        return self._y

    def get_state(self):
        return (self._u, self._y[0])

    def set_state(self, state):
        self._u, y = state
        self._y = [y]

    def terminate(self):
        self.terminated += 1


class Integrator(Component):
    """Continuous forward-Euler integrator: x_{k+1} = x_k + h*u_k, output x (initial x0).

    Input u has no start value, so it must be connected.
    """

    def __init__(self, name: str = "int", x0: float = 0.0):
        super().__init__(name, inputs=("u",), outputs=("x",), timing="continuous")
        self.x0 = x0
        self.terminated = 0

    def setup(self, start_time, step):
        self._x = [self.x0]
        self._u = 0.0

    def set_inputs(self, values):
        self._u = values[0]

    def do_step(self, t, h):
        self._x = [self._x[0] + h * self._u]

    def get_outputs(self):
        return self._x

    def terminate(self):
        self.terminated += 1


class Gain(Component):
    """Sampled: y = gain * u; input u without start value."""

    def __init__(self, name: str = "gain", gain: float = 1.0):
        super().__init__(name, inputs=("u",), outputs=("y",), timing="sampled")
        self.gain = gain
        self.terminated = 0

    def setup(self, start_time, step):
        self._u = 0.0
        self._y = [0.0]

    def set_inputs(self, values):
        self._u = values[0]

    def do_step(self, t, h):
        self._y = [self.gain * self._u]

    def get_outputs(self):
        return self._y

    def terminate(self):
        self.terminated += 1


class Failing(Counter):
    """A Counter whose `do_step` raises RuntimeError at step `fail_at`."""

    def __init__(self, name: str = "fail", fail_at: int = 5):
        super().__init__(name)
        self.fail_at = fail_at

    def do_step(self, t, h):
        if self._k == self.fail_at:
            raise RuntimeError(f"boom at step {self._k}")
        super().do_step(t, h)


class Interrupting(Counter):
    """A Counter whose `do_step` raises KeyboardInterrupt at step `at`."""

    def __init__(self, name: str = "intr", at: int = 3):
        super().__init__(name)
        self.at = at

    def do_step(self, t, h):
        if self._k == self.at:
            raise KeyboardInterrupt
        super().do_step(t, h)


class Accumulator(DerivedSignal):
    """Derived ``acc`` = running sum of ``signal``; reset to 0 (a state it cannot save)."""

    def __init__(self, signal: str = "counter.y"):
        super().__init__(["acc"], [signal])
        self.total = 0.0

    def reset(self):
        self.total = 0.0

    def compute(self, values):
        self.total += values[0]
        return (self.total,)
