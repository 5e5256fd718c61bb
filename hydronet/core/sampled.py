"""``SampledBlock``: a component computed outside the equations at a fixed communication step.

This is how a co-simulation unit (an FMU for Co-Simulation, a discrete controller) joins a circuit.
Its ``RealOutput`` ports are held constant between communication points: each output ``y`` gets
the equation ``y = held_y`` where ``held_y`` is an unconnected hidden ``RealInput`` (so it becomes
an external input of the System), and ``simulate`` sets it at every communication point:

1. ``exchange(t, inputs)``: the block receives its inputs (the circuit's values at ``t``) and
   returns its outputs at ``t`` (direct feed-through allowed);
2. the circuit integrates ``[t, t + step]`` with those outputs held;
3. ``advance(t, step)``: the block moves its own state to ``t + step``.
"""
from __future__ import annotations

from typing import Iterable

from .component import Component, Eq
from .ports import RealInput, RealOutput

__all__ = ["SampledBlock", "sampled_block_class", "HELD_PREFIX"]

HELD_PREFIX = "held_"


class SampledBlock(Component):
    """Base class of co-simulated blocks; subclasses implement the three hooks below.

    Attributes
    ----------
    step : float
        Communication step [s] (> 0), set by the subclass or the constructor.
    """

    partial = True
    step: float = 1e-3

    def output_names(self) -> list[str]:
        """Names of the held outputs (RealOutput ports)."""
        return [n for n, d in self._port_decls.items()
                if isinstance(d, RealOutput)]

    def input_names(self) -> list[str]:
        """Names of the inputs read from the circuit (RealInputs other than the held values)."""
        return [n for n, d in self._port_decls.items()
                if isinstance(d, RealInput) and not n.startswith(HELD_PREFIX)]

    def equations(self) -> Iterable[Eq]:
        return [Eq(getattr(self, n), getattr(self, HELD_PREFIX + n)) for n in self.output_names()]

    # -- hooks -------------------------------------------------------------------------------
    def begin(self, t0: float) -> None:
        """Prepare a run starting at ``t0`` [s] (instantiate, initialize)."""

    def exchange(self, t: float, inputs: dict[str, float]) -> dict[str, float]:
        """Take the inputs at ``t`` and return the outputs at ``t`` (by port name); each block defines it."""
        raise NotImplementedError(f"{type(self).__name__} must define exchange()")

    def advance(self, t: float, h: float) -> None:
        """Advance the block's own state from ``t`` to ``t + h``."""

    def end(self) -> None:
        """Release resources after a run."""


def sampled_block_class(name: str, inputs: list[tuple[str, str]], outputs: list[tuple[str, str]],
                        base: type = SampledBlock) -> type:
    """Create a SampledBlock subclass with the given (port name, unit) inputs and outputs."""
    attrs: dict = {"__doc__": f"Sampled block {name}: inputs {[n for n, _ in inputs]}, "
                              f"outputs {[n for n, _ in outputs]}."}
    for n, unit in inputs:
        attrs[n] = RealInput(f"input {n}", unit=unit or None)
    for n, unit in outputs:
        attrs[n] = RealOutput(f"output {n}", unit=unit or None)
        attrs[HELD_PREFIX + n] = RealInput(f"held value of {n} (set by the simulator)", unit=unit or None)
    cls = type(name, (base,), attrs)
    return cls
