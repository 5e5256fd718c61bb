"""``SampledBlock``: a component computed outside the equations at a fixed communication step.

This is how a co-simulation unit (an FMU for Co-Simulation, a discrete controller) joins a circuit.
Its ``RealOutput`` ports are held constant between communication points: each output ``y`` gets
the equation ``y = held_y`` where ``held_y`` is an unconnected hidden ``RealInput`` (so it becomes
an external input of the System), and ``simulate`` sets it at every communication point
``t_k = t_0 + k * step`` (the last step is shortened to end at ``t_end``):

1. ``exchange(t_k, inputs)``: the block receives its inputs (the circuit's values at ``t_k``,
   computed with the values held over the previous step) and returns its outputs at ``t_k``
   (direct feed-through allowed). These are the values **recorded** at ``t_k``.
2. ``advance(t_k, h)``: the block moves its own state to ``t_k + h`` (its inputs held at their
   ``t_k`` values); it may return a :class:`StopRequest` to end the run.
3. The circuit integrates ``[t_k, t_k + h]`` with the block's outputs held, at

   * ``order = "jacobi"``: the outputs at ``t_k`` from step 1 (block and circuit both advance
     from the values at ``t_k``; the circuit sees a block's output one step late);
   * ``order = "gauss-seidel"``: the outputs ``read(t_k + h)`` after step 2 (the block goes
     first; the circuit sees the block's new state at once, the block sees the circuit's values
     one step late).

Between communication points the recorded outputs are the held values the circuit integrated
with; at ``t_k`` they are those of step 1 (so a recorded output is the block's output at ``t_k``,
also at ``t_end``). Blocks due at the same ``t_k`` all read the circuit's values at ``t_k``
(Jacobi among blocks).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

from .component import Component, Eq
from .ports import RealInput, RealOutput

__all__ = ["SampledBlock", "StopRequest", "sampled_block_class", "HELD_PREFIX", "ORDERS"]

HELD_PREFIX = "held_"
ORDERS = ("jacobi", "gauss-seidel")


@dataclass(frozen=True)
class StopRequest:
    """A block's request to end the simulation (returned by :meth:`SampledBlock.advance`).

    Attributes
    ----------
    time : float
        The last time [s] the block reached (``t <= time <= t + h``); the circuit is integrated up
        to it and the run ends there.
    reason : str
        Why, in words (shown in ``Result.stats["terminated_by"]`` and the warning).
    """

    time: float
    reason: str


class SampledBlock(Component):
    """Base class of co-simulated blocks; subclasses implement the hooks below.

    Attributes
    ----------
    step : float
        Communication step [s] (> 0), set by the subclass or the constructor.
    order : {"jacobi", "gauss-seidel"}
        Coupling order with the circuit (see the module docstring); ``"gauss-seidel"`` needs
        :meth:`read`.
    """

    partial = True
    step: float = 1e-3
    order: str = "jacobi"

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

    def read(self, t: float) -> dict[str, float]:
        """The outputs at ``t`` after :meth:`advance`, without new inputs (for ``order="gauss-seidel"``
        and the last values after a :class:`StopRequest`)."""
        raise NotImplementedError(f"{type(self).__name__} must define read() for order='gauss-seidel'")

    def advance(self, t: float, h: float) -> "StopRequest | None":
        """Advance the block's own state from ``t`` to ``t + h`` [s]; a :class:`StopRequest` ends the run."""
        return None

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
