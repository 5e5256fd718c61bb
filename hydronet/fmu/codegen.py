"""C sources of an FMU: CasADi-generated model functions plus the data tables of the C core.

Generated functions (all SX, dense outputs, inputs ``t, x, z, p, u``):

``<id>_ode``     xdot
``<id>_out``     y (the exported non-state paths)
``<id>_alg``     g                      (only when nz > 0)
``<id>_algjac``  g, dg/dz               (only when nz > 0)
``<id>_jac``     d xdot/d[x, t], d xdot/dz, dg/d[x, t], dg/dz   (the CS integrator's Jacobian)
``<id>_dir``     forward mode: (t, x, z, p, u, dx, dz, du) -> (dg, dxdot, dy)
``<id>_breaks``  p -> event times [s] (``system.f_breaks``; non-finite rows mean no event)
``<id>_check``   p -> ok flags, 1 where a component constraint holds (``system.f_check``)
``<id>_show``    p -> the values the constraint messages quote (``system.f_show``)
``<id>_ind``     event indicators (switching functions, :mod:`hydronet.fmu.events`)

The last four are generated only when they have rows. ``hn_data.c`` also holds the parameter
ranges (declaration bounds, ``positive``) and ``hn_constraint_text``, which writes the refusal
message of a constraint (``owner.parameter: why``, the values in use filled in).
"""
from __future__ import annotations

import hashlib
import re
import string
import tempfile
import uuid
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from .errors import UnsupportedFeatureError
from .events import model_indicators
from .model import ExportModel, _as_sx, parameter_range
from .structure import model_symbols

__all__ = ["CSources", "generate_sources", "TEMPLATE_FILES"]

#: hand-written templates copied into every FMU
TEMPLATE_FILES = ("hn_core.h", "hn_core.c", "fmi2_wrapper.c", "fmi3_wrapper.c")


@dataclass
class CSources:
    """The C files of one FMU (name -> text) and the identity derived from them.

    Attributes
    ----------
    files : dict of str to str
        Every source and header, templates included.
    compile_units : list of str
        The ``.c`` files to compile for the requested FMI version.
    guid : str
        GUID / instantiation token (``{...}``), a hash of the generated model code.
    """

    files: dict[str, str]
    compile_units: list[str]
    guid: str


def _template(name: str) -> str:
    return resources.files("hydronet.fmu").joinpath("templates", name).read_text(encoding="utf-8")


def _c_string(text: str) -> str:
    out = text.replace("\\", "\\\\").replace('"', '\\"')
    return '"' + "".join(ch if 32 <= ord(ch) < 127 else f"\\x{ord(ch):02x}" for ch in out) + '"'


def _c_array(name: str, values: np.ndarray | list[float], size_macro: str) -> str:
    vals = [repr(float(v)) if np.isfinite(v) else ("INFINITY" if v > 0 else "-INFINITY") for v in values]
    if not vals:
        vals = ["0.0"]
    body = ",\n    ".join(", ".join(vals[i:i + 6]) for i in range(0, len(vals), 6))
    return f"const double {name}[{size_macro}] = {{\n    {body}\n}};\n"


def _dense(e: ca.SX) -> ca.SX:
    return ca.densify(e)


def _functions(model: ExportModel) -> list[ca.Function]:
    s = model_symbols(model)
    t, x, z, p, u = s["t"], s["x"], s["z"], s["p"], s["u"]
    xdot, g, y = s["xdot"], s["g"], s["y"]
    ident = model.identifier
    args = [t, x, z, p, u]
    names = ["t", "x", "z", "p", "u"]
    fns = [ca.Function(f"{ident}_ode", args, [_dense(xdot)], names, ["xdot"]),
           ca.Function(f"{ident}_out", args, [_dense(y)], names, ["y"])]
    xt = ca.vertcat(x, t)
    if model.nz:
        gz = _dense(ca.jacobian(g, z))
        fns.append(ca.Function(f"{ident}_alg", args, [_dense(g)], names, ["g"]))
        fns.append(ca.Function(f"{ident}_algjac", args, [_dense(g), gz], names, ["g", "gz"]))
        jac_out = [_dense(ca.jacobian(xdot, xt)), _dense(ca.jacobian(xdot, z)), _dense(ca.jacobian(g, xt)), gz]
    else:
        jac_out = [_dense(ca.jacobian(xdot, xt)), ca.SX(model.nx, 0), ca.SX(0, model.nx + 1), ca.SX(0, 0)]
    fns.append(ca.Function(f"{ident}_jac", args, jac_out, names, ["fv", "fz", "gv", "gz"]))
    dx = ca.SX.sym("dx", model.nx)
    dz = ca.SX.sym("dz", model.nz)
    du = ca.SX.sym("du", model.nu)
    known = ca.vertcat(x, z, u)
    seed = ca.vertcat(dx, dz, du)

    def fwd(e: ca.SX) -> ca.SX:
        if e.numel() == 0 or known.numel() == 0:
            return ca.SX.zeros(e.numel(), 1)
        return _dense(ca.jtimes(e, known, seed))

    fns.append(ca.Function(f"{ident}_dir", args + [dx, dz, du], [fwd(g), fwd(xdot), fwd(y)],
                           names + ["dx", "dz", "du"], ["dg", "dxdot", "dy"]))
    ind = model_indicators(model, s)
    if ind.numel() != model.n_indicators:   # the table and the code are derived from the same graph
        raise UnsupportedFeatureError(f"{model.model_name}: {ind.numel()} event indicators, the variable table "
                                      f"has {model.n_indicators}")
    if ind.numel():
        fns.append(ca.Function(f"{ident}_ind", args, [_dense(ind)], names, ["e"]))
    for attr, suffix, out in (("f_breaks", "breaks", "times"), ("f_check", "check", "ok"), ("f_show", "show", "shown")):
        f = _as_sx(model.system, attr)
        if f.numel_out(0):
            fns.append(ca.Function(f"{ident}_{suffix}", [p], [_dense(ca.vec(f(p)))], ["p"], [out]))
    return fns


#: a Python format spec that printf understands for a double, e.g. ``.3g``, ``10.4e``
_PRINTF_SPEC = re.compile(r"^[-+ 0#]?\d*(\.\d+)?[eEfFgG]$")


def _message_code(model: ExportModel, k: int) -> str:
    """C statements writing the message of constraint ``k`` into ``buf`` (see ``ConstraintSpec.text``)."""
    spec = model.system.constraints[k]
    p_index = {path: i for i, path in enumerate(model.system.parameters)}
    text = f"{spec.owner}.{spec.parameter}: ".replace("%", "%%")
    values: list[tuple[str, str]] = []
    try:
        parts = list(string.Formatter().parse(spec.message))
    except ValueError:
        parts = [(spec.message, None, None, None)]
    body = ""
    for literal, name, fmt_spec, conversion in parts:
        body += literal.replace("%", "%%")
        if name is None:
            continue
        if name in spec.names and spec.names[name] in p_index:
            source = f"p[{p_index[spec.names[name]]}]"
        elif name in spec.show:
            source = f"shown[{int(spec.show[name])}]"
        else:   # a field the message has no value for: say it as written, as ConstraintSpec.text does
            body, values = spec.message.replace("%", "%%"), []
            break
        c_fmt = "%" + fmt_spec if (not conversion and fmt_spec and _PRINTF_SPEC.match(fmt_spec)) else ""
        values.append((source, c_fmt))
        body += "%s"
    lines = [f"        char v[{max(len(values), 1)}][40];"]
    for j, (source, c_fmt) in enumerate(values):
        lines.append(f"        hn_format_value(v[{j}], sizeof(v[{j}]), {source}, {_c_string(c_fmt)});")
    args = "".join(f", v[{j}]" for j in range(len(values)))
    lines.append("        (void)v;")
    lines.append(f"        return snprintf(buf, n, {_c_string(text + body)}{args});")
    return "\n".join(lines)


def _constraint_text_c(model: ExportModel) -> str:
    cases = []
    for k in range(model.nchecks):
        cases.append(f"    case {k}: {{\n{_message_code(model, k)}\n    }}")
    body = "\n".join(cases)
    return ("/* the refusal message of constraint k, with the values in use (p, and shown = f_show(p)) */\n"
            "int hn_constraint_text(int k, const double* p, const double* shown, char* buf, size_t n) {\n"
            "    switch (k) {\n" + (body + "\n" if body else "") +
            "    default: (void)p; (void)shown; return snprintf(buf, n, \"constraint %d is violated\", k);\n"
            "    }\n}\n")


def _data_files(model: ExportModel, fns: list[ca.Function], guid: str, fmi_version: str,
                kinds: tuple[str, ...], rtol: float) -> tuple[str, str]:
    system = model.system
    ident = model.identifier
    sz = {k: max(getattr(f, f"sz_{k}")() for f in fns) for k in ("arg", "res", "iw", "w")}
    sz["arg"] = max(sz["arg"], 8)
    sz["res"] = max(sz["res"], 4)
    nshow = int(system.f_show.numel_out(0))
    tag = int(guid.strip("{}").replace("-", "")[:8], 16)
    loop_names = ", ".join(system.algebraics[:4]) + (", ..." if model.nz > 4 else "")
    names = [v.name for v in model.variables if v.role != "time"]
    lines = [
        "/* generated by hydronet.fmu: sizes and value-reference layout of the model */",
        "#ifndef HN_DATA_H", "#define HN_DATA_H", "#include <stddef.h>",
        f"#define HN_MODEL_IDENTIFIER {_c_string(ident)}",
        f"#define HN_GUID {_c_string(guid)}",
        f"#define HN_STATE_TAG 0x{tag:08x}u",
        f"#define HN_FMI_VERSION {_c_string(fmi_version)}",
        f"#define HN_HAS_ME {1 if 'ModelExchange' in kinds else 0}",
        f"#define HN_HAS_CS {1 if 'CoSimulation' in kinds else 0}",
        f"#define HN_DEFAULT_RTOL {rtol!r}",
        f"#define HN_LOOP_NAMES {_c_string(loop_names or 'none')}",
        f"#define HN_NX {model.nx}", f"#define HN_NZ {model.nz}", f"#define HN_NP {model.np_}",
        f"#define HN_NU {model.nu}", f"#define HN_NY {model.ny}",
        f"#define HN_NIND {model.n_indicators}", "#define HN_NIND_A ((HN_NIND) > 0 ? (HN_NIND) : 1)",
        f"#define HN_NBREAKS {model.nbreaks}", f"#define HN_NCHECK {model.nchecks}", f"#define HN_NSHOW {nshow}",
        "#define HN_NX_A ((HN_NX) > 0 ? (HN_NX) : 1)", "#define HN_NZ_A ((HN_NZ) > 0 ? (HN_NZ) : 1)",
        "#define HN_NP_A ((HN_NP) > 0 ? (HN_NP) : 1)", "#define HN_NU_A ((HN_NU) > 0 ? (HN_NU) : 1)",
        "#define HN_NY_A ((HN_NY) > 0 ? (HN_NY) : 1)", "#define HN_NBREAKS_A ((HN_NBREAKS) > 0 ? (HN_NBREAKS) : 1)",
        "#define HN_NCHECK_A ((HN_NCHECK) > 0 ? (HN_NCHECK) : 1)", "#define HN_NSHOW_A ((HN_NSHOW) > 0 ? (HN_NSHOW) : 1)",
        f"#define HN_VR_X0 {model.block_start('x')}u", f"#define HN_VR_DER0 {model.block_start('der')}u",
        f"#define HN_VR_P0 {model.block_start('p')}u", f"#define HN_VR_U0 {model.block_start('u')}u",
        f"#define HN_VR_Y0 {model.block_start('y')}u", f"#define HN_VR_E0 {model.block_start('e')}u",
        f"#define HN_VR_END {model.block_start('end')}u",
        f"#define HN_VR_TIME_REF {model.block_start('end')}u",
        "#define HN_NAMES_A ((HN_VR_END) > 0 ? (HN_VR_END) : 1)",
        f"#define HN_SZ_ARG {sz['arg']}", f"#define HN_SZ_RES {sz['res']}",
        f"#define HN_SZ_IW {max(sz['iw'], 1)}", f"#define HN_SZ_W {max(sz['w'], 1)}",
        f"#define HN_FUN_ODE {ident}_ode", f"#define HN_FUN_OUT {ident}_out",
        f"#define HN_FUN_ALG {ident}_alg", f"#define HN_FUN_ALGJAC {ident}_algjac",
        f"#define HN_FUN_JAC {ident}_jac", f"#define HN_FUN_DIR {ident}_dir",
        f"#define HN_FUN_BREAKS {ident}_breaks", f"#define HN_FUN_CHECK {ident}_check",
        f"#define HN_FUN_SHOW {ident}_show", f"#define HN_FUN_IND {ident}_ind",
        "extern const double hn_x_start[HN_NX_A];", "extern const double hn_x_nominal[HN_NX_A];",
        "extern const double hn_z_guess[HN_NZ_A];", "extern const double hn_z_nominal[HN_NZ_A];",
        "extern const double hn_p_default[HN_NP_A];", "extern const double hn_u_default[HN_NU_A];",
        "extern const double hn_p_min[HN_NP_A];", "extern const double hn_p_max[HN_NP_A];",
        "extern const int hn_p_positive[HN_NP_A];", "extern const char* const hn_names[HN_NAMES_A];",
        "int hn_constraint_text(int k, const double* p, const double* shown, char* buf, size_t n);",
        "#endif", "",
    ]
    header = "\n".join(lines)
    x0 = np.asarray(system.x_start(), dtype=float).reshape(-1)
    xn = np.asarray(system.x_nominal, dtype=float).reshape(-1)
    zg = np.asarray(system.z_guess(), dtype=float).reshape(-1) if model.nz else np.zeros(0)
    zn = np.asarray(system.z_nominal, dtype=float).reshape(-1) if model.nz else np.zeros(0)
    xn = np.where(np.abs(xn) > 0, np.abs(xn), 1.0)
    zn = np.where(np.abs(zn) > 0, np.abs(zn), 1.0)
    p0 = np.asarray(system.p_default, dtype=float).reshape(-1)
    u0 = np.asarray(system.u_default, dtype=float).reshape(-1)
    ranges = [parameter_range(system, path) for path in system.parameters]
    p_min = [-np.inf if lo is None else lo for lo, _ in ranges]
    p_max = [np.inf if hi is None else hi for _, hi in ranges]
    positive = [1 if system.declarations[path].positive else 0 for path in system.parameters] or [0]
    names_c = ",\n    ".join(_c_string(n) for n in names) if names else '""'
    body = [
        "/* generated by hydronet.fmu: start values, nominals and names */",
        "#include <math.h>", "#include <stdio.h>", '#include "hn_core.h"', "",
        _c_array("hn_x_start", x0, "HN_NX_A"), _c_array("hn_x_nominal", xn, "HN_NX_A"),
        _c_array("hn_z_guess", zg, "HN_NZ_A"), _c_array("hn_z_nominal", zn, "HN_NZ_A"),
        _c_array("hn_p_default", p0, "HN_NP_A"), _c_array("hn_u_default", u0, "HN_NU_A"),
        _c_array("hn_p_min", p_min, "HN_NP_A"), _c_array("hn_p_max", p_max, "HN_NP_A"),
        f"const int hn_p_positive[HN_NP_A] = {{{', '.join(str(v) for v in positive)}}};\n",
        f"const char* const hn_names[HN_NAMES_A] = {{\n    {names_c}\n}};\n",
        _constraint_text_c(model),
    ]
    return header, "\n".join(body)


def generate_sources(model: ExportModel, *, fmi_version: str, kinds: tuple[str, ...],
                     rtol: float = 1e-6) -> CSources:
    """Generate every C file of the FMU.

    Parameters
    ----------
    model : ExportModel
        The variable table.
    fmi_version : {"2.0", "3.0"}
        Selects the wrapper compiled in.
    kinds : tuple of str
        ``"ModelExchange"`` and/or ``"CoSimulation"``.
    rtol : float
        Default relative tolerance of the embedded CS integrator (an importer's tolerance overrides it).

    Returns
    -------
    CSources

    Raises
    ------
    UnsupportedFeatureError
        When CasADi cannot generate C for the model functions.
    """
    fns = _functions(model)
    try:
        cg = ca.CodeGenerator("hn_casadi.c", {"with_header": True, "with_export": False,
                                              "casadi_int": "long long int", "prefix": model.identifier + "_",
                                              "verbose": False})
        for f in fns:
            cg.add(f)
        with tempfile.TemporaryDirectory() as tmp:
            cg.generate(tmp + "/")
            casadi_c = Path(tmp, "hn_casadi.c").read_text()
            casadi_h = Path(tmp, "hn_casadi.h").read_text()
    except RuntimeError as exc:
        raise UnsupportedFeatureError(f"CasADi cannot generate C code for {model.model_name}: {exc}") from exc
    digest = hashlib.sha256()
    digest.update(casadi_c.encode())
    for v in model.variables:
        digest.update(f"{v.name}|{v.vr}|{v.causality}|{v.start!r}|{v.unit}\n".encode())
    digest.update(f"{fmi_version}|{sorted(kinds)}|{rtol!r}".encode())
    for path in model.system.parameters:
        decl = model.system.declarations[path]
        digest.update(f"{path}|{decl.bounds!r}|{decl.positive!r}\n".encode())
    for spec in model.system.constraints:
        digest.update(f"{spec.owner}|{spec.parameter}|{spec.message}|{sorted(spec.names.items())}|"
                      f"{sorted(spec.show.items())}\n".encode())
    guid = "{" + str(uuid.UUID(digest.hexdigest()[:32])) + "}"
    header, data = _data_files(model, fns, guid, fmi_version, kinds, rtol)
    files = {"hn_casadi.c": casadi_c, "hn_casadi.h": casadi_h, "hn_data.h": header, "hn_data.c": data}
    wrapper = "fmi2_wrapper.c" if fmi_version.startswith("2") else "fmi3_wrapper.c"
    for name in ("hn_core.h", "hn_core.c", wrapper):
        files[name] = _template(name)
    return CSources(files=files, compile_units=["hn_casadi.c", "hn_data.c", "hn_core.c", wrapper], guid=guid)
