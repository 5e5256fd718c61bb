"""A tiny hand-written FMI 2.0 Model Exchange FMU of a bouncing ball, built with the C compiler.

Written for the FMUComponent event tests: an FMU whose state event **re-initializes a continuous
state** (no tool on the package registry makes a Model Exchange FMU offline: pythonfmu makes
Co-Simulation only, and hydronet's exporter has no state resets). Model ([R], textbook):

    der(h) = v,   der(v) = -g,   event indicator z = h;
    at an event with h <= 0 and v < 0:  v := -e*v,  h := 0   (valuesOfContinuousStatesChanged).

Value references: 0 h [m] (output, start 1), 1 der(h), 2 v [m/s] (output, start 0), 3 der(v),
4 g [m/s2] (parameter 9.81), 5 e [1] (parameter 0.7), 6 t_kick [s] and 7 dv [m/s] (a time event:
``v := v + dv`` at ``t_kick``, announced by ``nextEventTime``; default never), 8 t_stop [s]
(``fmi2CompletedIntegratorStep`` asks to terminate from the first step at or after it; default
never), 9 n [1] (output, a discrete state: the number of impacts so far). Every FMI 2.0 function fmpy binds exists;
the ones the model does not need return fmi2Error.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

C_SOURCE = r"""
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

typedef struct { double r[10]; double time; int event_mode, kicked; const fmi2CallbackFunctions *cb; } Ball;
#define NR 10
#define B ((Ball *)c)

static void derivs(Ball *b) { b->r[1] = b->r[2]; b->r[3] = -b->r[4]; }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String loc,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    Ball *b;
    if (type != fmi2ModelExchange) return NULL;
    b = (Ball *)calloc(1, sizeof(Ball));
    if (!b) return NULL;
    b->r[0] = 1.0; b->r[2] = 0.0; b->r[4] = 9.81; b->r[5] = 0.7; b->cb = cb;
    b->r[6] = 1e300; b->r[7] = 0.0; b->r[8] = 1e300;      /* no kick, no stop request */
    b->r[9] = 0.0;                                          /* no impact yet */
    derivs(b);
    return b;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stop_on, fmi2Real t1) { B->time = t0; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { derivs(B); B->event_mode = 1; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    B->r[0] = 1.0; B->r[2] = 0.0; B->r[4] = 9.81; B->r[5] = 0.7;
    B->r[6] = 1e300; B->r[7] = 0.0; B->r[8] = 1e300; B->r[9] = 0.0; B->kicked = 0; derivs(B);
    return fmi2OK;
}
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    size_t i;
    derivs(B);
    for (i = 0; i < n; i++) { if (vr[i] >= NR) return fmi2Error; v[i] = B->r[vr[i]]; }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    size_t i;
    for (i = 0; i < n; i++) { if (vr[i] >= NR || vr[i] == 1 || vr[i] == 3 || vr[i] == 9) return fmi2Error; B->r[vr[i]] = v[i]; }
    derivs(B);
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
        const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[]) { return fmi2Error; }
fmi2Status fmi2EnterEventMode(fmi2Component c) { B->event_mode = 1; return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    if (!B->kicked && B->time >= B->r[6]) {     /* the time event: a velocity kick dv */
        B->kicked = 1;
        B->r[2] += B->r[7];
        info->valuesOfContinuousStatesChanged = fmi2True;
    }
    if (B->r[0] <= 0.0 && B->r[2] < 0.0) {      /* the impact: reverse and damp the velocity */
        B->r[0] = 0.0;
        B->r[2] = -B->r[5] * B->r[2];
        B->r[9] += 1.0;
        info->valuesOfContinuousStatesChanged = fmi2True;
    }
    if (!B->kicked && B->r[6] < 1e299) {        /* announce the kick */
        info->nextEventTimeDefined = fmi2True;
        info->nextEventTime = B->r[6];
    }
    derivs(B);
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { B->event_mode = 0; return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set, fmi2Boolean *enter, fmi2Boolean *term) {
    *enter = fmi2False; *term = B->time >= B->r[8] ? fmi2True : fmi2False; return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { B->time = t; return fmi2OK; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    if (n != 2) return fmi2Error;
    B->r[0] = x[0]; B->r[2] = x[1]; derivs(B); return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    if (n != 2) return fmi2Error;
    derivs(B); dx[0] = B->r[1]; dx[1] = B->r[3]; return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
    if (n != 1) return fmi2Error;
    z[0] = B->r[0]; return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    if (n != 2) return fmi2Error;
    x[0] = B->r[0]; x[1] = B->r[2]; return fmi2OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    size_t i; for (i = 0; i < n; i++) x[i] = 1.0; return fmi2OK;
}
"""

MODEL_DESCRIPTION = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="bouncing" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
  numberOfEventIndicators="1" generationTool="hydronet tests (hand-written)">
  <ModelExchange modelIdentifier="bouncing" completedIntegratorStepNotNeeded="false"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <ScalarVariable name="h" valueReference="0" causality="output" variability="continuous" initial="exact">
      <Real start="1" unit="m"/></ScalarVariable>
    <ScalarVariable name="der(h)" valueReference="1" causality="local" variability="continuous" initial="calculated">
      <Real derivative="1" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="2" causality="output" variability="continuous" initial="exact">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="der(v)" valueReference="3" causality="local" variability="continuous" initial="calculated">
      <Real derivative="3" unit="m/s2"/></ScalarVariable>
    <ScalarVariable name="g" valueReference="4" causality="parameter" variability="fixed" initial="exact">
      <Real start="9.81" unit="m/s2"/></ScalarVariable>
    <ScalarVariable name="e" valueReference="5" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.7"/></ScalarVariable>
    <ScalarVariable name="t_kick" valueReference="6" causality="parameter" variability="fixed" initial="exact">
      <Real start="1e300" unit="s"/></ScalarVariable>
    <ScalarVariable name="dv" valueReference="7" causality="parameter" variability="fixed" initial="exact">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="t_stop" valueReference="8" causality="parameter" variability="fixed" initial="exact">
      <Real start="1e300" unit="s"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="9" causality="output" variability="discrete" initial="exact">
      <Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="10" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies="3"/>
      <Unknown index="4" dependencies=""/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2"/>
      <Unknown index="4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def build_bouncing_ball(folder: Path) -> Path:
    """Compile the model and zip it as ``folder/bouncing.fmu`` (Linux x86-64 binary).

    Raises
    ------
    RuntimeError
        No C compiler on this machine, or not Linux (the FMU has a linux64 binary only).
    """
    import fmpy
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None or not sys.platform.startswith("linux"):
        raise RuntimeError("building the bouncing-ball FMU needs a C compiler on Linux")
    headers = Path(fmpy.__file__).parent / "c-code"
    folder.mkdir(parents=True, exist_ok=True)
    src, lib = folder / "bouncing.c", folder / "bouncing.so"
    src.write_text(C_SOURCE)
    subprocess.run([cc, "-shared", "-fPIC", "-O1", "-I", str(headers), "-o", str(lib), str(src)],
                   check=True, capture_output=True)
    fmu = folder / "bouncing.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", MODEL_DESCRIPTION)
        z.write(lib, "binaries/linux64/bouncing.so")
        z.write(src, "sources/bouncing.c")
    return fmu
