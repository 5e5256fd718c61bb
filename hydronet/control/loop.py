"""``closed_loop``: a plant circuit, a control law, a reference and an optional observer wired into
one new :class:`~hydronet.Circuit` (which compiles, simulates, linearizes and exports as one FMU).

Wiring
------
* Plant input: each input path of the law's model (``"src.u"``, a ``RealInput`` of a plant
  component) is driven by the law's output. If the circuit drives that input (a ``Constant``,
  ``Step``... connected to it) the driving output is disconnected (the block stays, unused); an
  unconnected input (a system input) is simply connected. A dynamically extended input
  (``affine(..., extend=...)``, model input ``der(<input>.ext)``) gets an
  :class:`~hydronet.components.Integrator` ``<names['ext']>_<k>`` between law and plant whose
  output is also the law's state ``<input>.ext``.
* Measurement: a state the law needs is read from the plant by a *tap*
  (:mod:`hydronet.control.taps`): the owning component is replaced in the copy by an identical
  instance with an extra ``RealOutput tap_<local>`` (``m.v`` -> ``m.tap_v``), an ideal measurement.
  Every plant variable can be measured this way (states, port pressures and flows, forces).
  With an observer, the states it estimates come from its ``x_hat`` outputs and *every* one of its
  measurements from a tap: measurement ``k`` (``observer.measured[k]``, or
  ``observer.model.outputs[k]`` for an observer without ``measured``) drives
  ``observer.measurement_port(k)`` -- one port ``y`` for the single-output observers, ``y_0, y_1,
  ...`` for :class:`~hydronet.control.observers_multi.PlacedGainObserver` and the disturbance
  observers of :mod:`hydronet.control.disturbance` (which measure states, not model outputs).
  States the observer does not estimate are still tapped.
* Names: the plant keeps every component name and path (so ``result["m.a.s"]`` is the same
  variable in open and closed loop); the law, reference and observer are added as ``names``
  (default ``{"law": "law", "reference": "ref", "observer": "observer", "ext": "ext"}``).
"""
from __future__ import annotations

from typing import Any, Sequence

from ..circuit import Circuit
from ..core import Component
from ..core.ports import Port
from ..errors import ConnectionError_, ModelError, UnknownPathError
from ..util import suggest
from .taps import all_connections, copy_circuit, find_component, tap_components

__all__ = ["closed_loop"]

_NAMES = {"law": "law", "reference": "ref", "observer": "observer", "ext": "ext"}


def _owner_local(system: Any, path: str) -> tuple[str, str]:
    info = system.variables.get(path)
    if info is None:
        raise UnknownPathError(f"closed_loop: '{path}' is not a variable of the plant {system.name}"
                               f"{suggest(path, list(system.variables))}")
    return info.owner, path[len(info.owner) + 1:]


def _signal_group(port: Port, connections: list[tuple[Port, ...]]) -> list[Port]:
    """Ports connected to ``port`` (transitively), ``port`` included."""
    group, todo = {id(port): port}, [port]
    while todo:
        p = todo.pop()
        for ports in connections:
            if any(q is p for q in ports):
                for q in ports:
                    if id(q) not in group:
                        group[id(q)] = q
                        todo.append(q)
    return list(group.values())


def _observer_measurements(observer: Any) -> list[str]:
    """The plant paths an observer measures, in the order of its measurement ports.

    ``observer.measured`` where the block has it (every observer of :mod:`hydronet.control`),
    else ``observer.model.outputs``; each index must have a ``measurement_port``, so that no
    measurement input is left unconnected (an unconnected RealInput would become a free system
    input, i.e. a measurement of zero).
    """
    measured = getattr(observer, "measured", None)
    if measured is None:
        model = getattr(observer, "model", None)
        if model is None or not hasattr(model, "outputs"):
            raise ConnectionError_(f"closed_loop: the observer {type(observer).__name__} names no measurements; "
                                   "it needs 'measured' (plant paths) or a 'model' with 'outputs'")
        measured = model.outputs
    paths = [str(path) for path in measured]
    if not hasattr(observer, "measurement_port"):
        raise ConnectionError_(f"closed_loop: the observer {type(observer).__name__} has no measurement_port(k); "
                               "an observer block needs one RealInput per measured variable")
    for k, path in enumerate(paths):
        try:
            observer.measurement_port(k)
        except (IndexError, KeyError) as exc:
            raise ConnectionError_(f"closed_loop: the observer {type(observer).__name__} measures {paths} but has "
                                   f"no measurement port {k} (for '{path}'): {exc}") from exc
    return paths


def _reference_outputs(ref: Any, n: int, where: str) -> list[Port]:
    """The RealOutputs of a reference block: ``y`` and, for ``n > 1``, ``d1 .. d<n-1>``."""
    ports = ref.__dict__.get("_ports", {})
    names = ["y"] + [f"d{j}" for j in range(1, n)]
    missing = [nm for nm in names if nm not in ports]
    if missing:
        raise ConnectionError_(f"closed_loop: the reference block for {where} ({type(ref).__name__}) needs the "
                               f"RealOutputs {names}; it lacks {missing}. Use a block with an output 'y' (Step, "
                               f"Constant, Ramp...) for reference='filter', or "
                               f"hydronet.control.SmoothStep(order=r) for reference='derivatives'")
    return [ports[nm] for nm in names]


def closed_loop(circuit: Circuit, law: Any, reference: Any, observer: Any = None,
                measure: Sequence[str] | None = None, *, name: str | None = None,
                names: dict[str, str] | None = None) -> Circuit:
    """Wire plant, law, reference and observer into a new circuit (see the module docstring).

    Parameters
    ----------
    circuit : Circuit
        The plant, as used for the law's model (``affine(hn.compile(circuit), ...)``); not changed.
    law : FeedbackLinearization or another law of :mod:`hydronet.control`
        Its ``model`` names the plant inputs, outputs and states.
    reference : Component or list of Component
        One block per output: with a filtering law a block with a RealOutput ``y`` (``Step``,
        ``Constant``, ``Ramp``, ``Sine``, ``Table``); with ``reference="derivatives"`` a block
        with ``y, d1 .. d<r>`` (:class:`~hydronet.control.SmoothStep`). Added under
        ``names["reference"]`` (``ref``; ``ref_<i>`` for several).
    observer : observer block, optional
        :class:`~hydronet.control.HighGainObserver`, :class:`~hydronet.control.TrackingObserver` or
        :class:`~hydronet.control.ExtendedLuenberger` (one measurement),
        :class:`~hydronet.control.observers_multi.PlacedGainObserver` (several) or a disturbance
        observer; its estimates replace the tapped states and every measurement port is wired.
    measure : list of str, optional
        Plant variable paths fed to the observer's measurement inputs ``measurement_port(k)``, in
        its order (default ``observer.measured``, else ``observer.model.outputs``). Without an observer it must be omitted or list every model
        state (full state feedback).
    name : str, optional
        Circuit name (default ``<circuit name>_closed_loop``).
    names : dict, optional
        Component names of the added blocks (keys ``law``, ``reference``, ``observer``, ``ext``).

    Returns
    -------
    Circuit

    Raises
    ------
    UnknownPathError
        A model input or state, or a measured path, that the plant does not have.
    ConnectionError_
        A plant input that is not a ``RealInput``; a reference block without the outputs needed;
        an observer that does not fit the law (inputs) or lacks a measurement port for one of
        its measured variables.
    ModelError
        A name of an added block already used in the plant; ``measure`` without an observer that
        misses states.
    """
    model = law.model
    system = model.system
    nm = dict(_NAMES, **(names or {}))
    refs = list(reference) if isinstance(reference, (list, tuple)) else [reference]
    if len(refs) != model.ny:
        raise ModelError(f"closed_loop: {model.ny} reference blocks are needed (one per output "
                         f"{model.outputs}), got {len(refs)}")
    for key in ("law", "reference", "observer"):
        if nm[key] in circuit.components:
            raise ModelError(f"closed_loop: the plant already has a component '{nm[key]}'; pass "
                             f"names={{'{key}': 'other_name'}}")
    if observer is None and measure is not None:
        missing = [s for s in model.states if s not in measure and s not in model.extended.values()]
        if missing:
            raise ModelError(f"closed_loop: without an observer the law needs every state measured; {missing} "
                             "are not in measure= (add an observer or measure them)")

    connections = all_connections(circuit)
    # -- plant inputs driven by the law (or by an integrator for extended inputs)
    drive: dict[str, Port] = {}          # plant input path -> the port that will drive it
    drop: set[int] = set()
    law_out: dict[str, Port] = {}        # model input path -> law output port
    ext_blocks: list[tuple[str, Component, str]] = []
    for j, mpath in enumerate(model.inputs):
        law_out[mpath] = law.input_port(j)
    plant_inputs = []
    for j, mpath in enumerate(model.inputs):
        original = next((p for p, e in model.extended.items() if f"der({e})" == mpath), None)
        plant_inputs.append((j, mpath, original or mpath))
    tap_requests: dict[str, list[str]] = {}     # component path -> local variables
    plant_ports: dict[str, Port] = {}
    for j, mpath, ppath in plant_inputs:
        owner, local = _owner_local(system, ppath)
        _, _, comp = find_component(circuit, owner)
        port = comp._ports.get(local)
        if port is None or not port.kind.signal or port.declaration.variables()[0].role != "input":
            raise ConnectionError_(f"closed_loop: plant input '{ppath}' is not a RealInput of {owner}; the law "
                                   "can drive only a signal input (a RealInput, e.g. ControlledFlowSource.u)")
        plant_ports[ppath] = port
        for q in _signal_group(port, connections):
            if q.declaration.variables()[0].role == "output":
                drop.add(id(q))              # the block that drove the input is disconnected
    # -- measured variables
    est_ports: dict[str, Port] = {}
    if observer is not None:
        for s in observer.model.states:
            est_ports[s] = observer.estimate_port(s)
    needed = [s for s in model.states if s not in est_ports and s not in model.extended.values()]
    # every measurement of the observer (one for the single-output observers, several for
    # PlacedGainObserver and the disturbance observers), in the order of its measurement ports
    obs_measured = _observer_measurements(observer) if observer is not None else []
    meas_paths = list(measure) if (observer is not None and measure is not None) else obs_measured
    if observer is not None and len(meas_paths) != len(obs_measured):
        raise ModelError(f"closed_loop: the observer measures {len(obs_measured)} variables "
                         f"{obs_measured}, measure= gives {len(meas_paths)}")
    for path in needed + meas_paths:
        owner, local = _owner_local(system, path)
        tap_requests.setdefault(owner, [])
        if local not in tap_requests[owner]:
            tap_requests[owner].append(local)
    replace, remap, taps = tap_components(circuit, tap_requests)
    out = copy_circuit(circuit, replace, remap, drop, name=name or f"{circuit.name}_closed_loop")
    plant_ports = {k: remap.get(id(p), p) for k, p in plant_ports.items()}

    # -- blocks
    out.add(nm["law"], law)
    if observer is not None:
        if observer is law:
            raise ModelError("closed_loop: the observer and the law are the same block")
        out.add(nm["observer"], observer)
    for k, (j, mpath, ppath) in enumerate(plant_inputs):
        if ppath == mpath:
            drive[ppath] = law_out[mpath]
            continue
        from ..components.control import Integrator
        ext_state = model.extended[ppath]
        x0 = float(model.x0[model.states.index(ext_state)])
        integ = out.add(f"{nm['ext']}_{k}", Integrator(y0=x0))
        out.connect(law_out[mpath], integ.u)
        drive[ppath] = integ.y
        est_ports.setdefault(ext_state, integ.y)
        ext_blocks.append((ppath, integ, ext_state))
    for ppath, port in plant_ports.items():
        out.connect(drive[ppath], port)
    # law states: estimates, integrator outputs, or taps
    for s in model.states:
        src = est_ports.get(s) or taps.get(s)
        if src is None:
            raise UnknownPathError(f"closed_loop: no signal for state '{s}' of the law")  # pragma: no cover
        out.connect(src, law.state_port(s))
    # observer inputs: measurements and the plant inputs
    if observer is not None:
        for k, path in enumerate(meas_paths):
            out.connect(taps[path], observer.measurement_port(k))
        for j, opath in enumerate(observer.model.inputs):
            src = law_out.get(opath) or drive.get(opath)
            if src is None:
                orig = next((p for p, e in observer.model.extended.items() if f"der({e})" == opath), None)
                raise ConnectionError_(f"closed_loop: the observer's input '{opath}' is not driven by the law "
                                       f"(law inputs {model.inputs}{'' if orig is None else ', extended ' + orig}); "
                                       "build the observer's model with the same inputs")
            out.connect(src, observer.input_port(j))
    # references
    for i, ref in enumerate(refs):
        rname = nm["reference"] if len(refs) == 1 else f"{nm['reference']}_{i}"
        out.add(rname, ref)
        law_ports = law.reference_ports(i)
        srcs = _reference_outputs(ref, len(law_ports), f"output {model.outputs[i]}")
        for a, b in zip(srcs, law_ports):
            out.connect(a, b)
    return out
