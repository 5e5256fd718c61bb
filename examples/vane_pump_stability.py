"""Stability of the vane pump with its passive regulator valve (thesis chapter 6, reference section 7).

Equilibrium stability of the circuit ``vane_pump_system`` versus load flow, viscosity and system
pressure (regulator channel length l_R): stability maps of the largest real part of the
eigenvalues, the Hopf crossings (where the cam ring's complex pair crosses the imaginary axis),
a limit cycle beyond a crossing found by simulation, the Table 6.2 derived values (cracking
pressure, regulator and cam ring natural frequencies and damping ratios), and the conditioning
gain of the thesis' scaling x_S = l_S*X_S, x_R = l_R*X_R, p = p_hat*P, t = T*tau (eq. 6.15).

    python examples/vane_pump_stability.py --out figures/ [--quick]

Writes stability_load_viscosity.png, stability_load_pressure.png, limit_cycle.png, summary.txt.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hydronet as hn  # noqa: E402
from hydronet.analysis import detect_limit_cycle, linearize, nondimensionalize, stability_map  # noqa: E402
from hydronet.analysis.linearize import modes_of  # noqa: E402
from hydronet.circuits.vane_pump import (VANE_PUMP_SYSTEM_DEFAULTS, cracking_pressure, damping_ratio,  # noqa: E402
                                         natural_frequency, regulated_start, system_pressure)

D = {k: v[0] for k, v in VANE_PUMP_SYSTEM_DEFAULTS.items()}


def derived_values(system: hn.System) -> list[str]:
    """Table 6.2 derived values in closed form and from the linearized mechanical subsystems."""
    lines = [f"regulator cracking pressure {cracking_pressure(D['F_R0'], D['A_R']) / 1e5:.3f} bar (F_R0/A_R)",
             f"system pressure (F_R0 + k_R*l_R)/A_R = {system_pressure(D['F_R0'], D['k_R'], D['l_R'], D['A_R']) / 1e5:.2f} bar"
             f" (l_R = {D['l_R'] * 1e3:.1f} mm; Table 6.2 range 8.2 .. 11.4 mm: "
             f"{system_pressure(D['F_R0'], D['k_R'], 0.0082, D['A_R']) / 1e5:.1f} .. "
             f"{system_pressure(D['F_R0'], D['k_R'], 0.0114, D['A_R']) / 1e5:.1f} bar)"]
    op = hn.steady_state(system, start=regulated_start())
    lm = linearize(system, op)
    for name, states, m, k, d in (("regulator spool", ["regulator.x", "regulator.v"], D["m_R"], D["k_R"], D["d_R"]),
                                  ("cam ring", ["ring.a.s", "ring.v"], D["m_PS"], D["k_S"], D["d_PS"])):
        idx = [lm.states.index(s) for s in states]
        mode = modes_of(lm.A[np.ix_(idx, idx)], states, lm.x_nominal[idx])[0]
        lines.append(f"{name}: closed form {natural_frequency(m, k):.2f} Hz, damping {damping_ratio(m, k, d):.3f}; "
                     f"linearized ({', '.join(mode.states)}) {mode.natural_frequency:.2f} Hz, damping {mode.damping:.3f}")
    lines.append(f"operating point: p_1 = {op['line.port.p'] / 1e5:.2f} bar, p_S = {op['chamber.port.p'] / 1e5:.2f} bar, "
                 f"x_S = {op['ring.a.s'] * 1e3:.3f} mm, x_R = {op['regulator.x'] * 1e3:.3f} mm, "
                 f"load {op['load.a.q'] * 6e4:.2f} l/min")
    lines.append("coupled modes at the default operating point:")
    lines += ["  " + row for row in lm.eig().table().splitlines()]
    sc = nondimensionalize(system, {"ring.a.s": D["e_max"], "ring.v": D["e_max"] * 125.0,
                                    "regulator.x": D["l_R"], "regulator.v": D["l_R"] * 125.0,
                                    "line.port.p": 30e5, "chamber.port.p": 30e5}, time=1 / 125.0, op=op)
    lines.append(f"scaling (eq. 6.15, l_S = {D['e_max'] * 1e3:.1f} mm, l_R, p_hat = 30 bar, T = 8 ms): condition "
                 f"number {sc.cond_before:.3g} -> {sc.cond_after:.3g}")
    return lines


def hopf_points(system: hn.System, sm, other: str, fixed: dict) -> list[dict]:
    """The refined crossings of a map, with the load flow and the crossing frequency there."""
    out = []
    for A, val in sm.crossings:
        pr = {**fixed, "load.A": A, other: val}
        st = regulated_start(l_R=val) if other == "regulator.l_R" else regulated_start()
        op = hn.steady_state(system, params=pr, start=st)
        d = linearize(system, op).eig().dominant
        out.append(dict(A=A, value=val, q=op["load.a.q"], p1=op["line.port.p"], f=d.frequency, states=d.states,
                        op=op))
    return out


def plot_map(sm, hopf: list[dict], other: str, label: str, file: Path) -> None:
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    q = sm.values["load.a.q"] * 6e4
    for j, val in enumerate(sm.axes[1][1]):
        ax.semilogx(q[:, j], sm.max_real[:, j], ".-", label=f"{label} = {val:.3g}")
        bx.semilogx(q[:, j], sm.frequency[:, j], ".-")
    for h in hopf:
        ax.plot(h["q"] * 6e4, 0.0, "kx", ms=9)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylim(-35.0, 5.0)
    ax.set_xlabel("load flow [l/min]")
    ax.set_ylabel("max Re(lambda) [1/s]")
    ax.set_title(f"stability of the operating point (x: Hopf) vs load and {label}", fontsize=9)
    ax.legend(fontsize=7)
    bx.set_ylim(0, 30)
    bx.set_xlabel("load flow [l/min]")
    bx.set_ylabel("frequency of the least stable mode [Hz]")
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--quick", action="store_true", help="coarse grids and a short simulation (tests)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    system = hn.compile(hn.circuits.get("vane_pump_system", load="orifice"))
    summary = ["vane pump with passive regulator valve: stability study", ""] + derived_values(system) + [""]

    n_load = 10 if args.quick else 30
    loads = np.geomspace(5e-8, 1.4e-5, n_load)
    etas = [0.01, 0.4] if args.quick else [0.005, 0.01, 0.03, 0.1, 0.2, 0.4]
    lrs = [0.0082, 0.0114] if args.quick else list(np.linspace(0.0082, 0.0114, 5))
    workers = 0 if args.quick else None
    sm_eta = stability_map(system, {"load.A": loads}, {"fluid.eta": etas}, start=regulated_start(), workers=workers,
                           outputs=["load.a.q", "line.port.p"])
    hopf_eta = hopf_points(system, sm_eta, "fluid.eta", {})
    sm_lr = stability_map(system, {"load.A": loads}, {"regulator.l_R": lrs}, params={"fluid.eta": 0.4},
                          start=regulated_start(), workers=workers, outputs=["load.a.q", "line.port.p"])
    hopf_lr = hopf_points(system, sm_lr, "regulator.l_R", {"fluid.eta": 0.4})
    plot_map(sm_eta, hopf_eta, "fluid.eta", "eta [Pa s]", out / "stability_load_viscosity.png")
    plot_map(sm_lr, hopf_lr, "regulator.l_R", "l_R [m] (eta = 0.4 Pa s)", out / "stability_load_pressure.png")

    summary.append("stability maps (load flow 0.16 .. 44 l/min):")
    for p, sm in (("fluid.eta", sm_eta), ("regulator.l_R", sm_lr)):
        summary.append("  " + sm.summary().splitlines()[1].strip() + f"  [vs {p}]")
    summary.append("Hopf crossings (complex pair on the imaginary axis, unstable below the load flow):")
    for h in hopf_eta + hopf_lr:
        summary.append(f"  load.A = {h['A']:.4g} m^2 (load flow {h['q'] * 6e4:.3f} l/min, p_1 = {h['p1'] / 1e5:.2f} bar)"
                       f" at eta = {h['op'].p[system.parameters.index('fluid.eta')]:.3g} Pa s, "
                       f"l_R = {h['op'].p[system.parameters.index('regulator.l_R')] * 1e3:.2f} mm: "
                       f"{h['f']:.3f} Hz, states {', '.join(h['states'][:3])}")
    if not hopf_eta:
        summary.append("  none in the ranges mapped")

    # limit cycle beyond the crossing at the default system pressure and the coldest oil
    fig, axs = plt.subplots(2, 2, figsize=(11, 6))
    cold = [h for h in hopf_eta if h["value"] == max(etas)]
    if cold:
        h = cold[0]
        pr = {"load.A": 0.8 * h["A"], "fluid.eta": h["value"]}
        op = hn.steady_state(system, params=pr, start=regulated_start())
        st = {k: op[k] for k in system.states}
        st["line.port.p"] += 0.1e5
        t_end = 6.0 if args.quick else 12.0
        res = hn.simulate(system, t_end, params=pr, start=st, n_points=int(500 * t_end) + 1, rtol=1e-7, atol=1e-9)
        lc = detect_limit_cycle(res, "line.port.p", t_from=t_end - 3.0)
        lx = detect_limit_cycle(res, "regulator.x", t_from=t_end - 3.0)
        ls = detect_limit_cycle(res, "ring.a.s", t_from=t_end - 3.0)
        summary.append(f"limit cycle at 0.8 x the critical load area (load {op['load.a.q'] * 6e4:.3f} l/min, "
                       f"eta = {h['value']:.3g} Pa s), 0.1 bar kick:")
        summary.append(f"  {lc}")
        summary.append(f"  period {lc.period * 1e3:.1f} ms ({lc.frequency:.3f} Hz) vs the crossing frequency "
                       f"{h['f']:.3f} Hz; amplitudes: p_1 {lc.amplitude / 1e5:.3f} bar, x_R {lx.amplitude * 1e3:.3f} mm "
                       f"(overlap {D['u'] * 1e3:.2f} mm), x_S {ls.amplitude * 1e6:.1f} um")
        w = res.t > t_end - 1.0
        axs[0, 0].plot(res.t, res["line.port.p"] / 1e5, lw=0.7)
        axs[0, 0].set_ylabel("p_1 [bar]")
        axs[0, 1].plot(res.t[w], res["regulator.x"][w] * 1e3, lw=0.8)
        axs[0, 1].axhline((D["l_R"] + D["u"]) * 1e3, color="k", ls="--", lw=0.7)
        axs[0, 1].axhline((D["l_R"] - D["u"]) * 1e3, color="k", ls="--", lw=0.7)
        axs[0, 1].set_ylabel("x_R [mm] (dashed: overlap)")
        axs[1, 0].plot(res.t[w], res["ring.a.s"][w] * 1e3, lw=0.8)
        axs[1, 0].set_ylabel("x_S [mm]")
        axs[1, 1].plot(res["regulator.x"][w] * 1e3, res["line.port.p"][w] / 1e5, lw=0.8)
        axs[1, 1].set_xlabel("x_R [mm]")
        axs[1, 1].set_ylabel("p_1 [bar]")
        for a in (axs[0, 0], axs[0, 1], axs[1, 0]):
            a.set_xlabel("t [s]")
        fig.suptitle(f"limit cycle beyond the Hopf point: {lc.frequency:.2f} Hz (crossing {h['f']:.2f} Hz)", fontsize=10)
    else:
        axs[0, 0].text(0.1, 0.5, "no Hopf crossing in the mapped range")
    fig.tight_layout()
    fig.savefig(out / "limit_cycle.png", dpi=110)
    plt.close(fig)
    text = "\n".join(summary) + "\n"
    (out / "summary.txt").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
