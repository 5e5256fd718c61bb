/* hydronet FMI 2.0 wrapper (Model Exchange and Co-Simulation) around hn_core.
 * Part of hydronet; template copied into every exported FMU. The FMI headers come from the
 * importer (or from fmpy's c-code folder when hydronet builds the binary).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "hn_core.h"

/* state machine */
#define M_INSTANTIATED (1 << 0)
#define M_INIT (1 << 1)
#define M_EVENT (1 << 2)
#define M_CONT (1 << 3)
#define M_STEP (1 << 4)
#define M_TERMINATED (1 << 5)
#define M_ERROR (1 << 6)
#define M_ANY (M_INSTANTIATED | M_INIT | M_EVENT | M_CONT | M_STEP | M_TERMINATED | M_ERROR)

typedef struct {
    hn_model* m;
    fmi2CallbackFunctions cb;
    fmi2Type type;
    char name[256];
    double stop_time;
    int stop_defined;
    int step_status;   /* status of the last doStep */
} hn_fmi2;

typedef struct {
    hn_snapshot s;
} hn_fmi2_state;

static void hn_fmi2_log(void* env, int level, const char* category, const char* message) {
    hn_fmi2* c = (hn_fmi2*)env;
    fmi2Status st = level == HN_LOG_ERROR ? fmi2Error : (level == HN_LOG_WARNING ? fmi2Warning : fmi2OK);
    if (c && c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, st, category, "%s", message);
}

static void* hn_default_calloc(size_t n, size_t size) { return calloc(n, size); }
static void hn_default_free(void* p) { free(p); }

/* 1 when the call is allowed in the current mode; logs an error otherwise */
static int hn_allowed(hn_fmi2* c, int modes, const char* fname) {
    if (!c) return 0;
    if (c->m->s.mode & modes) return 1;
    hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "%s: not allowed in the current state (%d)", fname,
            c->m->s.mode);
    return 0;
}

#define HN_CHECK(modes, fname)                                            \
    hn_fmi2* c = (hn_fmi2*)comp;                                          \
    if (!c) return fmi2Error;                                             \
    if (!hn_allowed(c, (modes), (fname))) return fmi2Error

#define HN_CHECK_ME(fname)                                                                     \
    if (c->type != fmi2ModelExchange) {                                                        \
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "%s: only for Model Exchange", (fname)); \
        return fmi2Error;                                                                      \
    }
#define HN_CHECK_CS(fname)                                                                    \
    if (c->type != fmi2CoSimulation) {                                                        \
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "%s: only for Co-Simulation", (fname)); \
        return fmi2Error;                                                                     \
    }

/* ------------------------------------------------------------------------------------------ */

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    HN_CHECK(M_ANY, "fmi2SetDebugLogging");
    (void)nCategories;
    (void)categories;
    c->m->log_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    hn_fmi2* c;
    hn_calloc_fn alloc = hn_default_calloc;
    hn_free_fn release = hn_default_free;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions && functions->allocateMemory && functions->freeMemory) {
        alloc = functions->allocateMemory;
        release = functions->freeMemory;
    }
    c = (hn_fmi2*)alloc(1, sizeof(hn_fmi2));
    if (!c) return NULL;
    if (functions) c->cb = *functions;
    c->type = fmuType;
    strncpy(c->name, instanceName ? instanceName : "", sizeof(c->name) - 1);
    c->m = hn_new(alloc, release, hn_fmi2_log, c, loggingOn ? 1 : 0);
    if (!c->m) {
        release(c);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, HN_GUID) != 0) {
        hn_fmi2_log(c, HN_LOG_ERROR, "logStatusError", "fmi2Instantiate: wrong GUID (the FMU does not match its modelDescription.xml)");
        hn_delete(c->m);
        release(c);
        return NULL;
    }
#if !HN_HAS_ME
    if (fmuType == fmi2ModelExchange) {
        hn_fmi2_log(c, HN_LOG_ERROR, "logStatusError", "fmi2Instantiate: this FMU has no Model Exchange interface");
        hn_delete(c->m);
        release(c);
        return NULL;
    }
#endif
#if !HN_HAS_CS
    if (fmuType == fmi2CoSimulation) {
        hn_fmi2_log(c, HN_LOG_ERROR, "logStatusError", "fmi2Instantiate: this FMU has no Co-Simulation interface");
        hn_delete(c->m);
        release(c);
        return NULL;
    }
#endif
    c->m->s.mode = M_INSTANTIATED;
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    hn_fmi2* c = (hn_fmi2*)comp;
    hn_free_fn release;
    if (!c) return;
    release = c->m->free_fn;
    hn_delete(c->m);
    release(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    HN_CHECK(M_INSTANTIATED, "fmi2SetupExperiment");
    if (toleranceDefined && tolerance > 0.0) c->m->s.rtol = tolerance;
    c->m->s.t = startTime;
    c->stop_defined = stopTimeDefined ? 1 : 0;
    c->stop_time = stopTime;
    hn_invalidate(c->m);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    HN_CHECK(M_INSTANTIATED, "fmi2EnterInitializationMode");
    c->m->s.mode = M_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    char why[512];
    HN_CHECK(M_INIT, "fmi2ExitInitializationMode");
    if (hn_check_constraints(c->m, why, sizeof(why))) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2ExitInitializationMode: parameter values refused: %s", why);
        c->m->s.mode = M_ERROR;
        return fmi2Error;
    }
    if (hn_derivatives(c->m)) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "initialization failed: the model equations cannot be evaluated at the start values");
        c->m->s.mode = M_ERROR;
        return fmi2Error;
    }
    c->m->s.mode = c->type == fmi2ModelExchange ? M_EVENT : M_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    HN_CHECK(M_EVENT | M_CONT | M_STEP | M_ERROR, "fmi2Terminate");
    c->m->s.mode = M_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    HN_CHECK(M_ANY, "fmi2Reset");
    c->m->s.mode = M_INSTANTIATED;
    hn_reset(c->m);
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------ */
/* get / set                                                                                    */

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    size_t i;
    HN_CHECK(M_INIT | M_EVENT | M_CONT | M_STEP | M_TERMINATED | M_ERROR, "fmi2GetReal");
    for (i = 0; i < nvr; i++) {
        int rc = hn_get_real(c->m, vr[i], &value[i]);
        if (rc == -2) {
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2GetReal: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
        if (rc) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    HN_CHECK(M_ANY, "fmi2GetInteger");
    (void)value;
    if (nvr > 0) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2GetInteger: unknown value reference %u (no Integer variables)", vr[0]);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    HN_CHECK(M_ANY, "fmi2GetBoolean");
    (void)value;
    if (nvr > 0) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2GetBoolean: unknown value reference %u (no Boolean variables)", vr[0]);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    HN_CHECK(M_ANY, "fmi2GetString");
    (void)value;
    if (nvr > 0) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2GetString: unknown value reference %u (no String variables)", vr[0]);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    size_t i;
    int params_set = 0;
    char why[400];
    double psave[HN_NP_A];
    HN_CHECK(M_INSTANTIATED | M_INIT | M_EVENT | M_CONT | M_STEP, "fmi2SetReal");
    memcpy(psave, c->m->s.p, sizeof(psave));
    for (i = 0; i < nvr; i++) {
        int idx, kind = hn_vr_kind(vr[i], &idx), mode = c->m->s.mode, rc;
        if (kind == HN_VR_INVALID) {
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2SetReal: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
        if (kind == HN_VR_STATE && !(mode & (M_INSTANTIATED | M_INIT))) {
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2SetReal: state %s can only be set before initialization ends%s",
                    hn_vr_name(vr[i]), c->type == fmi2ModelExchange ? " (use fmi2SetContinuousStates)" : "");
            return fmi2Error;
        }
        if (kind == HN_VR_PARAM && (mode & M_CONT)) {
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2SetReal: parameter %s can only be changed in event mode", hn_vr_name(vr[i]));
            return fmi2Error;
        }
        if (kind == HN_VR_PARAM) {
            if (hn_param_violation(idx, value[i], why, sizeof(why))) {
                hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2SetReal: parameter %s: %s", hn_vr_name(vr[i]), why);
                goto refuse;
            }
            params_set = 1;
        }
        rc = hn_set_real(c->m, vr[i], value[i]);
        if (rc) {
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2SetReal: %s is calculated and cannot be set", hn_vr_name(vr[i]));
            return fmi2Error;
        }
    }
    /* cross-parameter constraints: checked once the whole call is applied; before initialization
     * ends they are checked by fmi2ExitInitializationMode (the importer may still be setting the others) */
    if (params_set && !(c->m->s.mode & (M_INSTANTIATED | M_INIT)) && hn_check_constraints(c->m, why, sizeof(why))) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2SetReal: parameter values refused: %s", why);
        goto refuse;
    }
    return fmi2OK;
refuse:
    /* a refused call changes no parameter */
    memcpy(c->m->s.p, psave, sizeof(psave));
    hn_params_changed(c->m);
    return fmi2Error;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    HN_CHECK(M_ANY, "fmi2SetInteger");
    (void)value;
    if (nvr > 0) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2SetInteger: unknown value reference %u", vr[0]);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    HN_CHECK(M_ANY, "fmi2SetBoolean");
    (void)value;
    if (nvr > 0) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2SetBoolean: unknown value reference %u", vr[0]);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    HN_CHECK(M_ANY, "fmi2SetString");
    (void)value;
    if (nvr > 0) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2SetString: unknown value reference %u", vr[0]);
        return fmi2Error;
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------ */
/* FMU state                                                                                    */

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate* FMUstate) {
    hn_fmi2_state* st;
    HN_CHECK(M_ANY, "fmi2GetFMUstate");
    st = (hn_fmi2_state*)(*FMUstate);
    if (!st) {
        st = (hn_fmi2_state*)(c->cb.allocateMemory ? c->cb.allocateMemory(1, sizeof(hn_fmi2_state))
                                                   : calloc(1, sizeof(hn_fmi2_state)));
        if (!st) return fmi2Error;
    }
    st->s = c->m->s;
    *FMUstate = st;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    HN_CHECK(M_ANY, "fmi2SetFMUstate");
    if (!FMUstate) return fmi2Error;
    c->m->s = ((hn_fmi2_state*)FMUstate)->s;
    hn_params_changed(c->m);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate* FMUstate) {
    HN_CHECK(M_ANY, "fmi2FreeFMUstate");
    if (FMUstate && *FMUstate) {
        if (c->cb.freeMemory) c->cb.freeMemory(*FMUstate); else free(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t* size) {
    HN_CHECK(M_ANY, "fmi2SerializedFMUstateSize");
    (void)FMUstate;
    *size = sizeof(hn_snapshot) + sizeof(unsigned int);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    unsigned int tag = HN_STATE_TAG;
    HN_CHECK(M_ANY, "fmi2SerializeFMUstate");
    if (!FMUstate || size < sizeof(hn_snapshot) + sizeof(tag)) return fmi2Error;
    memcpy(serializedState, &tag, sizeof(tag));
    memcpy(serializedState + sizeof(tag), &((hn_fmi2_state*)FMUstate)->s, sizeof(hn_snapshot));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate* FMUstate) {
    unsigned int tag;
    hn_fmi2_state* st;
    HN_CHECK(M_ANY, "fmi2DeSerializeFMUstate");
    if (size != sizeof(hn_snapshot) + sizeof(tag)) return fmi2Error;
    memcpy(&tag, serializedState, sizeof(tag));
    if (tag != HN_STATE_TAG) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2DeSerializeFMUstate: the state belongs to another model");
        return fmi2Error;
    }
    st = (hn_fmi2_state*)(*FMUstate);
    if (!st) {
        st = (hn_fmi2_state*)(c->cb.allocateMemory ? c->cb.allocateMemory(1, sizeof(hn_fmi2_state))
                                                   : calloc(1, sizeof(hn_fmi2_state)));
        if (!st) return fmi2Error;
    }
    memcpy(&st->s, serializedState + sizeof(tag), sizeof(hn_snapshot));
    *FMUstate = st;
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------ */
/* directional derivatives                                                                      */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    double dx[HN_NX_A], du[HN_NU_A], dxdot[HN_NX_A], dy[HN_NY_A];
    size_t i;
    int k, idx;
    HN_CHECK(M_INIT | M_EVENT | M_CONT | M_STEP | M_TERMINATED | M_ERROR, "fmi2GetDirectionalDerivative");
    for (k = 0; k < HN_NX_A; k++) dx[k] = 0.0;
    for (k = 0; k < HN_NU_A; k++) du[k] = 0.0;
    for (i = 0; i < nKnown; i++) {
        int kind = hn_vr_kind(vKnown_ref[i], &idx);
        if (kind == HN_VR_STATE) dx[idx] += dvKnown[i];
        else if (kind == HN_VR_INPUT) du[idx] += dvKnown[i];
        else {
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError",
                    "fmi2GetDirectionalDerivative: known %u (%s) is not a state or an input", vKnown_ref[i],
                    hn_vr_name(vKnown_ref[i]));
            return fmi2Error;
        }
    }
    if (hn_directional(c->m, dx, du, dxdot, dy)) return fmi2Error;
    for (i = 0; i < nUnknown; i++) {
        int kind = hn_vr_kind(vUnknown_ref[i], &idx);
        switch (kind) {
        case HN_VR_DER: dvUnknown[i] = dxdot[idx]; break;
        case HN_VR_OUTPUT: dvUnknown[i] = dy[idx]; break;
        case HN_VR_STATE: dvUnknown[i] = dx[idx]; break;
        case HN_VR_INPUT: dvUnknown[i] = du[idx]; break;
        default:
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError",
                    "fmi2GetDirectionalDerivative: unknown %u (%s) is not a derivative, output, state or input",
                    vUnknown_ref[i], hn_vr_name(vUnknown_ref[i]));
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Model Exchange                                                                               */

fmi2Status fmi2EnterEventMode(fmi2Component comp) {
    HN_CHECK(M_EVENT | M_CONT, "fmi2EnterEventMode");
    HN_CHECK_ME("fmi2EnterEventMode");
    c->m->s.mode = M_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo* eventInfo) {
    double bp;
    HN_CHECK(M_EVENT, "fmi2NewDiscreteStates");
    HN_CHECK_ME("fmi2NewDiscreteStates");
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    bp = hn_next_breakpoint(c->m, c->m->s.t);
    if (isfinite(bp)) {
        eventInfo->nextEventTimeDefined = fmi2True;
        eventInfo->nextEventTime = bp;
    } else {
        eventInfo->nextEventTimeDefined = fmi2False;
        eventInfo->nextEventTime = 0.0;
    }
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) {
    HN_CHECK(M_EVENT, "fmi2EnterContinuousTimeMode");
    HN_CHECK_ME("fmi2EnterContinuousTimeMode");
    c->m->s.mode = M_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean* enterEventMode, fmi2Boolean* terminateSimulation) {
    HN_CHECK(M_CONT, "fmi2CompletedIntegratorStep");
    HN_CHECK_ME("fmi2CompletedIntegratorStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time) {
    HN_CHECK(M_EVENT | M_CONT, "fmi2SetTime");
    HN_CHECK_ME("fmi2SetTime");
    if (c->m->s.t != time) {
        c->m->s.t = time;
        hn_invalidate(c->m);
    }
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx) {
    size_t i;
    HN_CHECK(M_EVENT | M_CONT, "fmi2SetContinuousStates");
    HN_CHECK_ME("fmi2SetContinuousStates");
    if (nx != HN_NX) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2SetContinuousStates: nx = %u, expected %d", (unsigned)nx, HN_NX);
        return fmi2Error;
    }
    for (i = 0; i < nx; i++) c->m->s.x[i] = x[i];
    hn_invalidate(c->m);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real derivatives[], size_t nx) {
    size_t i;
    HN_CHECK(M_INIT | M_EVENT | M_CONT | M_TERMINATED | M_ERROR, "fmi2GetDerivatives");
    HN_CHECK_ME("fmi2GetDerivatives");
    if (nx != HN_NX) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2GetDerivatives: nx = %u, expected %d", (unsigned)nx, HN_NX);
        return fmi2Error;
    }
    if (hn_derivatives(c->m)) return fmi2Error;
    for (i = 0; i < nx; i++) derivatives[i] = c->m->xdot[i];
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real eventIndicators[], size_t ni) {
    HN_CHECK(M_INIT | M_EVENT | M_CONT | M_TERMINATED | M_ERROR, "fmi2GetEventIndicators");
    HN_CHECK_ME("fmi2GetEventIndicators");
    if (ni != HN_NIND) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2GetEventIndicators: ni = %u, the model has %d event indicators",
                (unsigned)ni, HN_NIND);
        return fmi2Error;
    }
    if (ni == 0) { (void)eventIndicators; return fmi2OK; }
    return hn_event_indicators(c->m, eventIndicators) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx) {
    size_t i;
    HN_CHECK(M_INIT | M_EVENT | M_CONT | M_TERMINATED | M_ERROR, "fmi2GetContinuousStates");
    HN_CHECK_ME("fmi2GetContinuousStates");
    if (nx != HN_NX) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2GetContinuousStates: nx = %u, expected %d", (unsigned)nx, HN_NX);
        return fmi2Error;
    }
    for (i = 0; i < nx; i++) x[i] = c->m->s.x[i];
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x_nominal[], size_t nx) {
    size_t i;
    HN_CHECK(M_ANY, "fmi2GetNominalsOfContinuousStates");
    HN_CHECK_ME("fmi2GetNominalsOfContinuousStates");
    if (nx != HN_NX) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2GetNominalsOfContinuousStates: nx = %u, expected %d", (unsigned)nx, HN_NX);
        return fmi2Error;
    }
    for (i = 0; i < nx; i++) x_nominal[i] = hn_x_nominal[i];
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Co-Simulation                                                                                */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    HN_CHECK(M_INSTANTIATED | M_INIT | M_STEP, "fmi2SetRealInputDerivatives");
    (void)vr; (void)nvr; (void)order; (void)value;
    hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2SetRealInputDerivatives: canInterpolateInputs is false");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    HN_CHECK(M_STEP | M_TERMINATED | M_ERROR, "fmi2GetRealOutputDerivatives");
    (void)vr; (void)nvr; (void)order; (void)value;
    hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    HN_CHECK(M_STEP, "fmi2DoStep");
    HN_CHECK_CS("fmi2DoStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!(communicationStepSize >= 0.0)) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2DoStep: negative communication step %g", communicationStepSize);
        return fmi2Error;
    }
    if (fabs(currentCommunicationPoint - c->m->s.t) > 1e-9 * (1.0 + fabs(c->m->s.t))) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError",
                "fmi2DoStep: currentCommunicationPoint %.17g differs from the FMU time %.17g",
                currentCommunicationPoint, c->m->s.t);
        return fmi2Error;
    }
    c->m->s.t = currentCommunicationPoint;
    if (hn_integrate(c->m, currentCommunicationPoint + communicationStepSize)) {
        c->step_status = fmi2Error;
        c->m->s.mode = M_ERROR;
        return fmi2Error;
    }
    c->step_status = fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    HN_CHECK(M_STEP, "fmi2CancelStep");
    hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi2CancelStep: doStep is synchronous");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status* value) {
    HN_CHECK(M_ANY, "fmi2GetStatus");
    if (s == fmi2DoStepStatus) { *value = (fmi2Status)c->step_status; return fmi2OK; }
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real* value) {
    HN_CHECK(M_ANY, "fmi2GetRealStatus");
    if (s == fmi2LastSuccessfulTime) { *value = c->m->s.t; return fmi2OK; }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer* value) {
    HN_CHECK(M_ANY, "fmi2GetIntegerStatus");
    (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean* value) {
    HN_CHECK(M_ANY, "fmi2GetBooleanStatus");
    if (s == fmi2Terminated) { *value = fmi2False; return fmi2OK; }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String* value) {
    HN_CHECK(M_ANY, "fmi2GetStringStatus");
    (void)s; (void)value;
    return fmi2Discard;
}
