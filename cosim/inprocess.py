"""In-process components: the blocks of `fmus.blocks` (the core objects behind named scalar
variables) behind the component interface, so the master runs them exactly as it runs the
FMUs built from the same blocks."""

from __future__ import annotations

from ..fmus.blocks import Block

from .component import Component

__all__ = ["BlockComponent"]


class BlockComponent(Component):
    """A block as a component; ``setup`` resets the block, so a system can be run repeatedly
    with identical results."""

    def __init__(self, name: str, block: Block):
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

    def get_state(self):
        return self.block.get_state()

    def set_state(self, state) -> None:
        self.block.set_state(state)

    def terminate(self) -> None:
        pass
