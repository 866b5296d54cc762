"""In-process components: any Python object of the `InProcessBlock` shape (named scalar
inputs and outputs, reset / initialize / step) behind the component interface, so the master
runs it exactly as it runs an FMU built from the same object.

The engine only describes the shape; the application's blocks (``fmus.blocks``) have it."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol

from .component import Component

__all__ = ["BlockComponent", "InProcessBlock"]


class InProcessBlock(Protocol):
    """What `BlockComponent` uses of the object it wraps.

    Attributes
    ----------
    inputs, outputs : sequence of str
        Names of the scalar real inputs and outputs, in vector order.
    timing : {"sampled", "continuous"}
        Meaning of the outputs after a step (see `cosim.component`).
    input_start : mapping of str to float
        Start value of the inputs that have one.
    u : list of float
        The inputs of the coming step, assigned (a fresh list) before each `step`.
    """

    inputs: Sequence[str]
    outputs: Sequence[str]
    timing: str
    input_start: Mapping[str, float]
    u: list[float]

    def reset(self) -> None:
        """Return to the initial state (before each run)."""

    def initialize(self) -> None:
        """End of initialization: `u` holds the initial inputs."""

    def step(self, h: float) -> None:
        """Advance by `h` s with the inputs in `u`."""

    def get_outputs(self) -> Sequence[float]:
        """All outputs, in `outputs` order."""

    def get_state(self) -> object:
        """An opaque snapshot of the state."""

    def set_state(self, state: object) -> None:
        """Restore a snapshot taken by `get_state`."""


class BlockComponent(Component):
    """A block as a component; ``setup`` resets the block, so a system can be run repeatedly
    with identical results. Its whole state is the block's (picklable), so a run of blocks can
    go in blocks of steps and rewind inside one (`cosim.blocks`)."""

    can_get_set_state = True
    can_serialize_state = True

    def __init__(self, name: str, block: InProcessBlock):
        super().__init__(name, inputs=block.inputs, outputs=block.outputs, timing=block.timing,
                         input_start=block.input_start)
        self.block = block

    def setup(self, start_time: float, step: float) -> None:
        self.block.reset()

    def exit_initialization(self) -> None:
        self.block.initialize()

    def set_inputs(self, values: list[float]) -> None:
        self.block.u = list(values)

    def do_step(self, t: float, h: float) -> None:
        self.block.step(h)

    def get_outputs(self) -> list[float]:
        return self.block.get_outputs()

    def get_state(self) -> tuple:
        """``(block state, inputs)``: the block's `get_state` and the inputs it holds."""
        return (self.block.get_state(), tuple(self.block.u))

    def set_state(self, state) -> None:
        block_state, inputs = state
        self.block.set_state(block_state)
        self.block.u = list(inputs)

    def terminate(self) -> None:
        pass
