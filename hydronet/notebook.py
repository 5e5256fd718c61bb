"""Rich display of hydronet objects in Jupyter: HTML for circuits, systems, results and analyses.

Jupyter calls an object's ``_repr_html_``; hydronet's classes delegate to the functions here, which
can also be called directly (and return plain ``str`` HTML, so they work in any front end that
shows HTML, or in a static page):

* :func:`circuit_html` -- the components (type, ports, parameters set away from their defaults)
  and the connections (one row per node), with the circuit's diagram when ``Circuit.draw`` exists;
* :func:`system_html` -- the structural report as a table, the states and the external inputs;
* :func:`result_html` -- a summary (grid, solver counters), the states' start, end, min and max,
  and the default plot inline;
* :func:`analysis_html` -- modes (:class:`~hydronet.analysis.Modes`, a
  :class:`~hydronet.analysis.LinearModel`'s eigenvalues), stability maps (summary and map), and
  any object with a ``table()`` or ``summary()`` text.

Figures are embedded as base64 PNG (``<img src="data:image/png;base64,...">``) so that a saved
notebook shows them without the kernel; they are closed after rendering, so the inline backend
does not draw them a second time.
"""
from __future__ import annotations

import base64
import html
import io
from typing import Any, Iterable, Sequence

import numpy as np

__all__ = ["circuit_html", "system_html", "result_html", "analysis_html", "figure_html", "table_html",
           "report_rows"]

#: at most this many states are drawn by :func:`result_html` (a plot of 100 curves says nothing)
MAX_PLOTTED = 6
#: at most this many rows in a table before it is cut (with a note saying how many were left out)
MAX_ROWS = 200

_STYLE = ("<style>.hydronet-repr table{border-collapse:collapse;font-size:0.9em;margin:0.3em 0}"
          ".hydronet-repr th,.hydronet-repr td{border:1px solid #ccc;padding:2px 6px;text-align:left;"
          "vertical-align:top}.hydronet-repr th{background:#f3f3f3}.hydronet-repr caption{text-align:left;"
          "font-weight:bold;padding:0.2em 0}</style>")


# -- building blocks -----------------------------------------------------------------------------------
def _esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _num(value: Any) -> str:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return _esc(value)
    return f"{x:.6g}"


def table_html(header: Sequence[str], rows: Iterable[Sequence[Any]], caption: str = "",
               max_rows: int = MAX_ROWS) -> str:
    """An HTML table; cells are escaped text, rows beyond ``max_rows`` are left out with a note."""
    rows = list(rows)
    head = "".join(f"<th>{_esc(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in r) + "</tr>" for r in rows[:max_rows])
    more = (f"<tr><td colspan='{len(header)}'>... {len(rows) - max_rows} more rows</td></tr>"
            if len(rows) > max_rows else "")
    cap = f"<caption>{_esc(caption)}</caption>" if caption else ""
    return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}{more}</tbody></table>"


def figure_html(fig: Any, *, close: bool = True, dpi: int = 80) -> str:
    """A matplotlib figure as an inline base64 PNG ``<img>``; closes the figure by default."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    if close:
        import matplotlib.pyplot as plt
        plt.close(fig)
    data = base64.b64encode(buf.getvalue()).decode("ascii")
    return f"<img alt='figure' src='data:image/png;base64,{data}'/>"


def _wrap(title: str, *parts: str) -> str:
    return (f"{_STYLE}<div class='hydronet-repr'><p><b>{_esc(title)}</b></p>" + "".join(parts) + "</div>")


# -- circuits ------------------------------------------------------------------------------------------
def _changed_parameters(comp: Any) -> str:
    """``name=value`` for the parameters of ``comp`` that differ from their declared default."""
    decls = getattr(type(comp), "_parameters", {})
    values = getattr(comp, "parameters", {})
    changed = [f"{n}={values[n]:.6g}" for n, d in decls.items() if n in values and values[n] != d.value]
    return ", ".join(changed)


def _port_label(circuit: Any, port: Any) -> str:
    for name, comp in circuit.components.items():
        if port.owner is comp:
            return f"{name}.{port.name}"
    for name, sub in circuit.components.items():      # a port exposed by a sub-circuit
        exposed = getattr(sub, "exposed", {})
        for pname, p in exposed.items():
            if p is port:
                return f"{name}.{pname}"
    return str(getattr(port, "path", port))


def _diagram(circuit: Any) -> str:
    """The circuit's drawing when ``Circuit.draw`` exists (an SVG string, an object with
    ``_repr_svg_``/``_repr_png_``, or a matplotlib figure), else ''. A drawing that fails is
    reported in the page rather than hiding the tables."""
    draw = getattr(type(circuit), "draw", None)
    if draw is None:
        return ""
    try:
        out = circuit.draw()
    except Exception as exc:  # the tables stay useful without the drawing; say why it is missing
        return f"<p><i>diagram not drawn: {_esc(type(exc).__name__)}: {_esc(exc)}</i></p>"
    return _figure_like(out)


def _figure_like(out: Any) -> str:
    """HTML of what a drawing call returned: SVG/HTML text, a figure, an axis, or a rich object."""
    if out is None:
        return ""
    if isinstance(out, str):
        return out if out.lstrip().startswith("<") else f"<pre>{_esc(out)}</pre>"
    if hasattr(out, "savefig"):
        return figure_html(out)
    if hasattr(out, "_repr_svg_"):
        return out._repr_svg_()
    if hasattr(out, "_repr_png_"):
        png = out._repr_png_()
        return f"<img alt='diagram' src='data:image/png;base64,{base64.b64encode(png).decode('ascii')}'/>"
    if hasattr(out, "figure") and hasattr(out.figure, "savefig"):     # a matplotlib axis
        return figure_html(out.figure)
    return f"<pre>{_esc(out)}</pre>"


def circuit_html(circuit: Any) -> str:
    """HTML of a :class:`~hydronet.Circuit`: components, connections, exposed ports, diagram.

    Parameters
    ----------
    circuit : Circuit
        Any circuit (compiled or not; nothing is compiled here).

    Returns
    -------
    str
        An HTML fragment.
    """
    comp_rows = []
    for name, comp in circuit.components.items():
        if hasattr(comp, "_port_decls"):
            ports = ", ".join(comp._port_decls)
            kind = type(comp).__name__
        else:                                           # a sub-circuit used as a component
            ports = ", ".join(getattr(comp, "exposed", {}))
            kind = f"Circuit {getattr(comp, 'name', '')}"
        comp_rows.append([name, kind, ports, _changed_parameters(comp)])
    conn_rows = [[i + 1, " — ".join(_port_label(circuit, p) for p in ports)]
                 for i, ports in enumerate(circuit.connections)]
    parts = [_diagram(circuit),
             table_html(["name", "type", "ports", "parameters set"], comp_rows,
                        f"{len(comp_rows)} components"),
             table_html(["node", "connected ports"], conn_rows, f"{len(conn_rows)} connections")]
    exposed = getattr(circuit, "exposed", {})
    if exposed:
        parts.append(table_html(["port", "inner port"], [[n, _port_label(circuit, p)] for n, p in exposed.items()],
                                "exposed ports"))
    desc = getattr(circuit, "description", "")
    if desc:
        parts.insert(0, f"<p>{_esc(desc.strip().splitlines()[0])}</p>")
    return _wrap(f"Circuit {circuit.name}", *parts)


# -- systems -------------------------------------------------------------------------------------------
def report_rows(report: str) -> list[tuple[str, str]]:
    """The structural report text of a System as (item, value) rows: one per top-level line
    (``states (3): a, b, c`` -> ``("states (3)", "a, b, c")``); indented lines below one join its
    value, one per line."""
    rows: list[list[str]] = []
    for line in report.splitlines()[1:]:                # line 0 is "system NAME"
        if not line.strip():
            continue
        depth = len(line) - len(line.lstrip())
        text = line.strip()
        if depth <= 2 or not rows:
            key, sep, value = text.partition(": ")
            if not sep:
                key, value = (text[:-1], "") if text.endswith(":") else (text, "")
            rows.append([key, value])
        else:
            rows[-1][1] = (rows[-1][1] + "\n" if rows[-1][1] else "") + text
    return [(k, v) for k, v in rows]


def system_html(system: Any) -> str:
    """HTML of a compiled :class:`~hydronet.System`: the structural report as a table, the states
    (unit, start, nominal, owner) and the external inputs.

    Parameters
    ----------
    system : System

    Returns
    -------
    str
    """
    report = table_html(["item", "value"], report_rows(system.report), "structure")
    report = report.replace("\n", "<br/>")
    starts = {s.path: s.value for s in system.state_starts}
    state_rows = []
    for i, path in enumerate(system.states):
        info = system.variables.get(path)
        state_rows.append([path, system.units.get(path, ""), _num(starts.get(path, np.nan)),
                           _num(system.x_nominal[i]), getattr(info, "owner", ""),
                           system.descriptions.get(path, getattr(info, "description", ""))])
    parts = [table_html(["state", "unit", "start", "nominal", "component", "description"], state_rows,
                        f"{system.nx} states"), report]
    if system.inputs:
        parts.append(table_html(["input", "unit"], [[u, system.units.get(u, "")] for u in system.inputs],
                                f"{len(system.inputs)} external inputs"))
    summary = (f"<p>{system.nx} states, {system.nz} tear variables, {len(system.parameters)} parameters, "
               f"{len(system.inputs)} inputs, {len(system.outputs)} outputs; compiled in "
               f"{system.compile_time:.3g} s</p>")
    return _wrap(f"System {system.name}", summary, *parts)


# -- results -------------------------------------------------------------------------------------------
def result_html(result: Any, paths: Sequence[str] | None = None, *, plot: bool = True) -> str:
    """HTML of a :class:`~hydronet.Result`: grid and solver counters, the start/end/min/max of
    ``paths`` (default: the states) and their plot (:meth:`Result.plot`, at most
    :data:`MAX_PLOTTED` curves).

    Parameters
    ----------
    result : Result
    paths : list of str, optional
        Variables to tabulate and plot; default the states.
    plot : bool
        Embed the plot (default True).

    Returns
    -------
    str
    """
    paths = list(paths) if paths is not None else list(result.states)
    t = result.t
    if len(t) == 0:
        return _wrap(f"Result {result.name}", "<p>empty (no output points)</p>")
    rows = []
    for p in paths:
        y = np.asarray(result[p], dtype=float)
        rows.append([p, result.units.get(p, ""), _num(y[0]), _num(y[-1]), _num(np.min(y)), _num(np.max(y))])
    stats = ", ".join(f"{k} {_num(v)}" for k, v in result.stats.items())
    summary = (f"<p>{len(t)} points, t = {t[0]:g} .. {t[-1]:g} s, solver {_esc(result.solver)}"
               + (f"; {_esc(stats)}" if stats else "") +
               (f"; events: {_esc(', '.join(f'{p} at {te:.6g} s' for p, te in result.events))}"
                if result.events else "") + "</p>")
    parts = [summary, table_html(["variable", "unit", "start", "end", "min", "max"], rows,
                                 f"{len(paths)} variables")]
    if plot and paths:
        shown = paths[:MAX_PLOTTED]
        note = "" if len(shown) == len(paths) else f"<p>plot: the first {len(shown)} of {len(paths)}</p>"
        parts += [note, figure_html(result.plot(*shown))]
    return _wrap(f"Result {result.name}", *parts)


# -- analysis results ----------------------------------------------------------------------------------
def _modes_table(modes: Any) -> str:
    rows = []
    for m in modes.modes:
        lam = m.eigenvalue
        share = ", ".join(f"{s} ({m.participation[s]:.2f})" for s in m.states)
        rows.append([f"{lam.real:.6g} {lam.imag:+.6g}j", _num(m.natural_frequency), _num(m.frequency),
                     _num(m.damping), "stable" if m.stable else "unstable", share])
    return table_html(["eigenvalue [1/s]", "f_n [Hz]", "f_d [Hz]", "damping", "", "states (participation)"],
                      rows, f"{len(rows)} modes, max Re = {modes.max_real:.6g} 1/s")


def analysis_html(obj: Any) -> str:
    """HTML of an analysis result.

    * :class:`~hydronet.analysis.Modes`: the mode table (eigenvalue, natural and damped frequency,
      damping ratio, states with their participation);
    * :class:`~hydronet.analysis.LinearModel`: sizes, inputs/outputs and its modes;
    * :class:`~hydronet.analysis.StabilityMap`: its summary and its plot;
    * anything else with ``table()`` or ``summary()`` (text, shown preformatted), else ``repr``.

    Parameters
    ----------
    obj : object

    Returns
    -------
    str
    """
    from .analysis import LinearModel, Modes, StabilityMap
    name = type(obj).__name__
    if isinstance(obj, Modes):
        return _wrap("Modes", _modes_table(obj))
    if isinstance(obj, LinearModel):
        head = (f"<p>{obj.nx} states; inputs: {_esc(', '.join(obj.inputs) or 'none')}; outputs: "
                f"{_esc(', '.join(obj.outputs) or 'none')}</p>")
        return _wrap("LinearModel", head, _modes_table(obj.eig()))
    if isinstance(obj, StabilityMap):
        fig = obj.plot()
        fig = fig if hasattr(fig, "savefig") else getattr(fig, "figure", fig)
        return _wrap("StabilityMap", f"<pre>{_esc(obj.summary())}</pre>", _figure_like(fig))
    for method in ("table", "summary"):
        fn = getattr(obj, method, None)
        if callable(fn):
            return _wrap(name, f"<pre>{_esc(fn())}</pre>")
    return _wrap(name, f"<pre>{_esc(repr(obj))}</pre>")
