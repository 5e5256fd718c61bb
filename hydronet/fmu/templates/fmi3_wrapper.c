/* hydronet FMI 3.0 wrapper (Model Exchange and Co-Simulation) around hn_core.
 * Part of hydronet; template copied into every exported FMU. The FMI headers come from the
 * importer (or from fmpy's c-code folder when hydronet builds the binary).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "hn_core.h"

#define M_INSTANTIATED (1 << 0)
#define M_INIT (1 << 1)
#define M_EVENT (1 << 2)
#define M_CONT (1 << 3)
#define M_STEP (1 << 4)
#define M_TERMINATED (1 << 5)
#define M_ERROR (1 << 6)
#define M_ANY (M_INSTANTIATED | M_INIT | M_EVENT | M_CONT | M_STEP | M_TERMINATED | M_ERROR)

#define HN_ME 1
#define HN_CS 2

typedef struct {
    hn_model* m;
    int type;
    int event_mode_used;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    char name[256];
    double stop_time;
    int stop_defined;
} hn_fmi3;

typedef struct {
    hn_snapshot s;
} hn_fmi3_state;

static void hn_fmi3_log(void* envp, int level, const char* category, const char* message) {
    hn_fmi3* c = (hn_fmi3*)envp;
    fmi3Status st = level == HN_LOG_ERROR ? fmi3Error : (level == HN_LOG_WARNING ? fmi3Warning : fmi3OK);
    if (c && c->log) c->log(c->env, st, category, message);
}

static void* hn_calloc3(size_t n, size_t size) { return calloc(n, size); }
static void hn_free3(void* p) { free(p); }

static int hn_allowed3(hn_fmi3* c, int modes, const char* fname) {
    if (c->m->s.mode & modes) return 1;
    hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "%s: not allowed in the current state (%d)", fname, c->m->s.mode);
    return 0;
}

#define HN_CHECK(modes, fname)                   \
    hn_fmi3* c = (hn_fmi3*)instance;             \
    if (!c) return fmi3Error;                    \
    if (!hn_allowed3(c, (modes), (fname))) return fmi3Error

#define HN_REQUIRE(cond, fname, what)                                                     \
    if (!(cond)) {                                                                        \
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "%s: %s", (fname), (what));         \
        return fmi3Error;                                                                 \
    }

static hn_fmi3* hn_instantiate3(int type, fmi3String instanceName, fmi3String token, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    hn_fmi3* c = (hn_fmi3*)calloc(1, sizeof(hn_fmi3));
    if (!c) return NULL;
    c->type = type;
    c->env = env;
    c->log = log;
    strncpy(c->name, instanceName ? instanceName : "", sizeof(c->name) - 1);
    c->m = hn_new(hn_calloc3, hn_free3, hn_fmi3_log, c, loggingOn ? 1 : 0);
    if (!c->m) { free(c); return NULL; }
    if (!token || strcmp(token, HN_GUID) != 0) {
        hn_fmi3_log(c, HN_LOG_ERROR, "logStatusError", "instantiate: wrong instantiationToken (the binary does not match modelDescription.xml)");
        hn_delete(c->m);
        free(c);
        return NULL;
    }
    c->m->s.mode = M_INSTANTIATED;
    return c;
}

/* ------------------------------------------------------------------------------------------ */

const char* fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    HN_CHECK(M_ANY, "fmi3SetDebugLogging");
    (void)nCategories; (void)categories;
    c->m->log_on = loggingOn ? 1 : 0;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath; (void)visible;
#if HN_HAS_ME
    return hn_instantiate3(HN_ME, instanceName, instantiationToken, loggingOn, instanceEnvironment, logMessage);
#else
    (void)instanceName; (void)instantiationToken; (void)loggingOn;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "this FMU has no Model Exchange interface");
    return NULL;
#endif
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
#if HN_HAS_CS
    {
        hn_fmi3* c = hn_instantiate3(HN_CS, instanceName, instantiationToken, loggingOn, instanceEnvironment, logMessage);
        if (c) c->event_mode_used = eventModeUsed ? 1 : 0;
        return c;
    }
#else
    (void)instanceName; (void)instantiationToken; (void)loggingOn; (void)eventModeUsed;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "this FMU has no Co-Simulation interface");
    return NULL;
#endif
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "Scheduled Execution is not supported");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    hn_fmi3* c = (hn_fmi3*)instance;
    if (!c) return;
    hn_delete(c->m);
    free(c);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    HN_CHECK(M_INSTANTIATED, "fmi3EnterInitializationMode");
    if (toleranceDefined && tolerance > 0.0) c->m->s.rtol = tolerance;
    c->m->s.t = startTime;
    c->stop_defined = stopTimeDefined ? 1 : 0;
    c->stop_time = stopTime;
    hn_invalidate(c->m);
    c->m->s.mode = M_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    char why[512];
    HN_CHECK(M_INIT, "fmi3ExitInitializationMode");
    if (hn_check_constraints(c->m, why, sizeof(why))) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3ExitInitializationMode: parameter values refused: %s", why);
        c->m->s.mode = M_ERROR;
        return fmi3Error;
    }
    if (hn_derivatives(c->m)) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "initialization failed: the model equations cannot be evaluated at the start values");
        c->m->s.mode = M_ERROR;
        return fmi3Error;
    }
    if (c->type == HN_ME || c->event_mode_used) c->m->s.mode = M_EVENT;
    else c->m->s.mode = M_STEP;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    HN_CHECK(M_EVENT | M_CONT | M_STEP, "fmi3EnterEventMode");
    HN_REQUIRE(c->type == HN_ME || c->event_mode_used, "fmi3EnterEventMode", "event mode is not used by this instance");
    c->m->s.mode = M_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    HN_CHECK(M_EVENT | M_CONT | M_STEP | M_ERROR, "fmi3Terminate");
    c->m->s.mode = M_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    HN_CHECK(M_ANY, "fmi3Reset");
    c->m->s.mode = M_INSTANTIATED;
    hn_reset(c->m);
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------------ */
/* get / set                                                                                    */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    size_t i;
    HN_CHECK(M_ANY, "fmi3GetFloat64");
    HN_REQUIRE(nValues == nValueReferences, "fmi3GetFloat64", "nValues must equal nValueReferences (all variables are scalars)");
    for (i = 0; i < nValueReferences; i++) {
        int rc = hn_get_real(c->m, valueReferences[i], &values[i]);
        if (rc == -2) {
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3GetFloat64: unknown value reference %u", valueReferences[i]);
            return fmi3Error;
        }
        if (rc) return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    size_t i;
    int params_set = 0;
    char why[400];
    double psave[HN_NP_A];
    HN_CHECK(M_INSTANTIATED | M_INIT | M_EVENT | M_CONT | M_STEP, "fmi3SetFloat64");
    HN_REQUIRE(nValues == nValueReferences, "fmi3SetFloat64", "nValues must equal nValueReferences (all variables are scalars)");
    memcpy(psave, c->m->s.p, sizeof(psave));
    for (i = 0; i < nValueReferences; i++) {
        int idx, kind = hn_vr_kind(valueReferences[i], &idx), mode = c->m->s.mode;
        if (kind == HN_VR_INVALID) {
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3SetFloat64: unknown value reference %u", valueReferences[i]);
            return fmi3Error;
        }
        if (kind == HN_VR_STATE && !(mode & (M_INSTANTIATED | M_INIT))) {
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3SetFloat64: state %s can only be set before initialization ends",
                    hn_vr_name(valueReferences[i]));
            return fmi3Error;
        }
        if (kind == HN_VR_PARAM && (mode & M_CONT)) {
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3SetFloat64: parameter %s can only be changed in event or step mode",
                    hn_vr_name(valueReferences[i]));
            return fmi3Error;
        }
        if (kind == HN_VR_PARAM) {
            if (hn_param_violation(idx, values[i], why, sizeof(why))) {
                hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3SetFloat64: parameter %s: %s", hn_vr_name(valueReferences[i]), why);
                goto refuse;
            }
            params_set = 1;
        }
        if (hn_set_real(c->m, valueReferences[i], values[i])) {
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3SetFloat64: %s is calculated and cannot be set",
                    hn_vr_name(valueReferences[i]));
            return fmi3Error;
        }
    }
    /* cross-parameter constraints: checked once the whole call is applied; before initialization
     * ends they are checked by fmi3ExitInitializationMode (the importer may still be setting the others) */
    if (params_set && !(c->m->s.mode & (M_INSTANTIATED | M_INIT)) && hn_check_constraints(c->m, why, sizeof(why))) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3SetFloat64: parameter values refused: %s", why);
        goto refuse;
    }
    return fmi3OK;
refuse:
    /* a refused call changes no parameter */
    memcpy(c->m->s.p, psave, sizeof(psave));
    hn_params_changed(c->m);
    return fmi3Error;
}

/* types without variables: any value reference is unknown */
#define HN_NO_VARS_GET(fname, T)                                                                           \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                     T values[], size_t nValues) {                                                         \
        HN_CHECK(M_ANY, #fname);                                                                           \
        (void)values; (void)nValues;                                                                       \
        if (nValueReferences > 0) {                                                                        \
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "%s: unknown value reference %u", #fname, valueReferences[0]); \
            return fmi3Error;                                                                              \
        }                                                                                                  \
        return fmi3OK;                                                                                     \
    }
#define HN_NO_VARS_SET(fname, T)                                                                           \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                     const T values[], size_t nValues) {                                                   \
        HN_CHECK(M_ANY, #fname);                                                                           \
        (void)values; (void)nValues;                                                                       \
        if (nValueReferences > 0) {                                                                        \
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "%s: unknown value reference %u", #fname, valueReferences[0]); \
            return fmi3Error;                                                                              \
        }                                                                                                  \
        return fmi3OK;                                                                                     \
    }

HN_NO_VARS_GET(fmi3GetFloat32, fmi3Float32)
HN_NO_VARS_GET(fmi3GetInt8, fmi3Int8)
HN_NO_VARS_GET(fmi3GetUInt8, fmi3UInt8)
HN_NO_VARS_GET(fmi3GetInt16, fmi3Int16)
HN_NO_VARS_GET(fmi3GetUInt16, fmi3UInt16)
HN_NO_VARS_GET(fmi3GetInt32, fmi3Int32)
HN_NO_VARS_GET(fmi3GetUInt32, fmi3UInt32)
HN_NO_VARS_GET(fmi3GetInt64, fmi3Int64)
HN_NO_VARS_GET(fmi3GetUInt64, fmi3UInt64)
HN_NO_VARS_GET(fmi3GetBoolean, fmi3Boolean)
HN_NO_VARS_GET(fmi3GetString, fmi3String)
HN_NO_VARS_SET(fmi3SetFloat32, fmi3Float32)
HN_NO_VARS_SET(fmi3SetInt8, fmi3Int8)
HN_NO_VARS_SET(fmi3SetUInt8, fmi3UInt8)
HN_NO_VARS_SET(fmi3SetInt16, fmi3Int16)
HN_NO_VARS_SET(fmi3SetUInt16, fmi3UInt16)
HN_NO_VARS_SET(fmi3SetInt32, fmi3Int32)
HN_NO_VARS_SET(fmi3SetUInt32, fmi3UInt32)
HN_NO_VARS_SET(fmi3SetInt64, fmi3Int64)
HN_NO_VARS_SET(fmi3SetUInt64, fmi3UInt64)
HN_NO_VARS_SET(fmi3SetBoolean, fmi3Boolean)
HN_NO_VARS_SET(fmi3SetString, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    HN_CHECK(M_ANY, "fmi3GetBinary");
    (void)valueSizes; (void)values; (void)nValues;
    HN_REQUIRE(nValueReferences == 0, "fmi3GetBinary", "no Binary variables");
    (void)valueReferences;
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    HN_CHECK(M_ANY, "fmi3SetBinary");
    (void)valueSizes; (void)values; (void)nValues;
    HN_REQUIRE(nValueReferences == 0, "fmi3SetBinary", "no Binary variables");
    (void)valueReferences;
    return fmi3OK;
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    HN_CHECK(M_ANY, "fmi3GetClock");
    (void)values; (void)valueReferences;
    HN_REQUIRE(nValueReferences == 0, "fmi3GetClock", "no clocks");
    return fmi3OK;
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    HN_CHECK(M_ANY, "fmi3SetClock");
    (void)values; (void)valueReferences;
    HN_REQUIRE(nValueReferences == 0, "fmi3SetClock", "no clocks");
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t* nDependencies) {
    HN_CHECK(M_ANY, "fmi3GetNumberOfVariableDependencies");
    (void)valueReference; (void)nDependencies;
    hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3GetNumberOfVariableDependencies: read the ModelStructure of modelDescription.xml");
    return fmi3Error;
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    HN_CHECK(M_ANY, "fmi3GetVariableDependencies");
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3GetVariableDependencies: read the ModelStructure of modelDescription.xml");
    return fmi3Error;
}

/* ------------------------------------------------------------------------------------------ */
/* FMU state                                                                                    */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* FMUState) {
    hn_fmi3_state* st;
    HN_CHECK(M_ANY, "fmi3GetFMUState");
    st = (hn_fmi3_state*)(*FMUState);
    if (!st) {
        st = (hn_fmi3_state*)calloc(1, sizeof(hn_fmi3_state));
        if (!st) return fmi3Error;
    }
    st->s = c->m->s;
    *FMUState = st;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    HN_CHECK(M_ANY, "fmi3SetFMUState");
    HN_REQUIRE(FMUState != NULL, "fmi3SetFMUState", "null state");
    c->m->s = ((hn_fmi3_state*)FMUState)->s;
    hn_params_changed(c->m);
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* FMUState) {
    HN_CHECK(M_ANY, "fmi3FreeFMUState");
    if (FMUState && *FMUState) {
        free(*FMUState);
        *FMUState = NULL;
    }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t* size) {
    HN_CHECK(M_ANY, "fmi3SerializedFMUStateSize");
    (void)FMUState;
    *size = sizeof(hn_snapshot) + sizeof(unsigned int);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) {
    unsigned int tag = HN_STATE_TAG;
    HN_CHECK(M_ANY, "fmi3SerializeFMUState");
    HN_REQUIRE(FMUState && size >= sizeof(hn_snapshot) + sizeof(tag), "fmi3SerializeFMUState", "buffer too small");
    memcpy(serializedState, &tag, sizeof(tag));
    memcpy(serializedState + sizeof(tag), &((hn_fmi3_state*)FMUState)->s, sizeof(hn_snapshot));
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState* FMUState) {
    unsigned int tag;
    hn_fmi3_state* st;
    HN_CHECK(M_ANY, "fmi3DeserializeFMUState");
    HN_REQUIRE(size == sizeof(hn_snapshot) + sizeof(tag), "fmi3DeserializeFMUState", "wrong size");
    memcpy(&tag, serializedState, sizeof(tag));
    HN_REQUIRE(tag == HN_STATE_TAG, "fmi3DeserializeFMUState", "the state belongs to another model");
    st = (hn_fmi3_state*)(*FMUState);
    if (!st) {
        st = (hn_fmi3_state*)calloc(1, sizeof(hn_fmi3_state));
        if (!st) return fmi3Error;
    }
    memcpy(&st->s, serializedState + sizeof(tag), sizeof(hn_snapshot));
    *FMUState = st;
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------------ */
/* derivatives                                                                                  */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    double dx[HN_NX_A], du[HN_NU_A], dxdot[HN_NX_A], dy[HN_NY_A];
    size_t i;
    int k, idx;
    HN_CHECK(M_INIT | M_EVENT | M_CONT | M_STEP | M_TERMINATED | M_ERROR, "fmi3GetDirectionalDerivative");
    HN_REQUIRE(nSeed == nKnowns && nSensitivity == nUnknowns, "fmi3GetDirectionalDerivative",
               "nSeed must equal nKnowns and nSensitivity nUnknowns (all variables are scalars)");
    for (k = 0; k < HN_NX_A; k++) dx[k] = 0.0;
    for (k = 0; k < HN_NU_A; k++) du[k] = 0.0;
    for (i = 0; i < nKnowns; i++) {
        int kind = hn_vr_kind(knowns[i], &idx);
        if (kind == HN_VR_STATE) dx[idx] += seed[i];
        else if (kind == HN_VR_INPUT) du[idx] += seed[i];
        else {
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3GetDirectionalDerivative: known %u (%s) is not a state or an input",
                    knowns[i], hn_vr_name(knowns[i]));
            return fmi3Error;
        }
    }
    if (hn_directional(c->m, dx, du, dxdot, dy)) return fmi3Error;
    for (i = 0; i < nUnknowns; i++) {
        switch (hn_vr_kind(unknowns[i], &idx)) {
        case HN_VR_DER: sensitivity[i] = dxdot[idx]; break;
        case HN_VR_OUTPUT: sensitivity[i] = dy[idx]; break;
        case HN_VR_STATE: sensitivity[i] = dx[idx]; break;
        case HN_VR_INPUT: sensitivity[i] = du[idx]; break;
        default:
            hn_logf(c->m, HN_LOG_ERROR, "logStatusError",
                    "fmi3GetDirectionalDerivative: unknown %u (%s) is not a derivative, output, state or input",
                    unknowns[i], hn_vr_name(unknowns[i]));
            return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    HN_CHECK(M_ANY, "fmi3GetAdjointDerivative");
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3GetAdjointDerivative: providesAdjointDerivatives is false");
    return fmi3Error;
}

/* ------------------------------------------------------------------------------------------ */
/* configuration, clocks (not used)                                                             */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    HN_CHECK(M_ANY, "fmi3EnterConfigurationMode");
    hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3EnterConfigurationMode: the model has no structural parameters");
    return fmi3Error;
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    HN_CHECK(M_ANY, "fmi3ExitConfigurationMode");
    hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3ExitConfigurationMode: the model has no structural parameters");
    return fmi3Error;
}

#define HN_NO_CLOCKS(fname, ...)                                                                     \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference valueReferences[],              \
                     size_t nValueReferences, __VA_ARGS__) {                                         \
        HN_CHECK(M_ANY, #fname);                                                                     \
        (void)valueReferences;                                                                       \
        HN_REQUIRE(nValueReferences == 0, #fname, "the model has no clocks");                       \
        return fmi3OK;                                                                               \
    }

HN_NO_CLOCKS(fmi3GetIntervalDecimal, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
HN_NO_CLOCKS(fmi3GetIntervalFraction, fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
HN_NO_CLOCKS(fmi3GetShiftDecimal, fmi3Float64 shifts[])
HN_NO_CLOCKS(fmi3GetShiftFraction, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
HN_NO_CLOCKS(fmi3SetIntervalDecimal, const fmi3Float64 intervals[])
HN_NO_CLOCKS(fmi3SetIntervalFraction, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
HN_NO_CLOCKS(fmi3SetShiftDecimal, const fmi3Float64 shifts[])
HN_NO_CLOCKS(fmi3SetShiftFraction, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    HN_CHECK(M_EVENT | M_STEP, "fmi3EvaluateDiscreteStates");
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate,
                                    fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged,
                                    fmi3Boolean* valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined,
                                    fmi3Float64* nextEventTime) {
    double bp;
    HN_CHECK(M_EVENT, "fmi3UpdateDiscreteStates");
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = fmi3False;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = fmi3False;
    bp = c->type == HN_ME ? hn_next_breakpoint(c->m, c->m->s.t) : INFINITY;
    if (nextEventTimeDefined) *nextEventTimeDefined = isfinite(bp) ? fmi3True : fmi3False;
    if (nextEventTime) *nextEventTime = isfinite(bp) ? bp : 0.0;
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Model Exchange                                                                               */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    HN_CHECK(M_EVENT, "fmi3EnterContinuousTimeMode");
    HN_REQUIRE(c->type == HN_ME, "fmi3EnterContinuousTimeMode", "only for Model Exchange");
    c->m->s.mode = M_CONT;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation) {
    HN_CHECK(M_CONT, "fmi3CompletedIntegratorStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    HN_CHECK(M_EVENT | M_CONT, "fmi3SetTime");
    HN_REQUIRE(c->type == HN_ME, "fmi3SetTime", "only for Model Exchange");
    if (c->m->s.t != time) { c->m->s.t = time; hn_invalidate(c->m); }
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates) {
    size_t i;
    HN_CHECK(M_EVENT | M_CONT, "fmi3SetContinuousStates");
    HN_REQUIRE(c->type == HN_ME, "fmi3SetContinuousStates", "only for Model Exchange");
    HN_REQUIRE(nContinuousStates == HN_NX, "fmi3SetContinuousStates", "wrong number of states");
    for (i = 0; i < nContinuousStates; i++) c->m->s.x[i] = continuousStates[i];
    hn_invalidate(c->m);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates) {
    size_t i;
    HN_CHECK(M_INIT | M_EVENT | M_CONT | M_TERMINATED | M_ERROR, "fmi3GetContinuousStateDerivatives");
    HN_REQUIRE(nContinuousStates == HN_NX, "fmi3GetContinuousStateDerivatives", "wrong number of states");
    if (hn_derivatives(c->m)) return fmi3Error;
    for (i = 0; i < nContinuousStates; i++) derivatives[i] = c->m->xdot[i];
    return fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    HN_CHECK(M_INIT | M_EVENT | M_CONT | M_TERMINATED | M_ERROR, "fmi3GetEventIndicators");
    HN_REQUIRE(nEventIndicators == HN_NIND, "fmi3GetEventIndicators", "nEventIndicators differs from the model's number");
    if (nEventIndicators == 0) { (void)eventIndicators; return fmi3OK; }
    return hn_event_indicators(c->m, eventIndicators) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    size_t i;
    HN_CHECK(M_ANY, "fmi3GetContinuousStates");
    HN_REQUIRE(nContinuousStates == HN_NX, "fmi3GetContinuousStates", "wrong number of states");
    for (i = 0; i < nContinuousStates; i++) continuousStates[i] = c->m->s.x[i];
    return fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates) {
    size_t i;
    HN_CHECK(M_ANY, "fmi3GetNominalsOfContinuousStates");
    HN_REQUIRE(nContinuousStates == HN_NX, "fmi3GetNominalsOfContinuousStates", "wrong number of states");
    for (i = 0; i < nContinuousStates; i++) nominals[i] = hn_x_nominal[i];
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* nEventIndicators) {
    HN_CHECK(M_ANY, "fmi3GetNumberOfEventIndicators");
    *nEventIndicators = HN_NIND;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* nContinuousStates) {
    HN_CHECK(M_ANY, "fmi3GetNumberOfContinuousStates");
    *nContinuousStates = HN_NX;
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Co-Simulation                                                                                */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    HN_CHECK(M_EVENT, "fmi3EnterStepMode");
    HN_REQUIRE(c->type == HN_CS, "fmi3EnterStepMode", "only for Co-Simulation");
    c->m->s.mode = M_STEP;
    return fmi3OK;
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    HN_CHECK(M_ANY, "fmi3GetOutputDerivatives");
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3GetOutputDerivatives: maxOutputDerivativeOrder is 0");
    return fmi3Error;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean* eventHandlingNeeded,
                      fmi3Boolean* terminateSimulation, fmi3Boolean* earlyReturn, fmi3Float64* lastSuccessfulTime) {
    HN_CHECK(M_STEP, "fmi3DoStep");
    HN_REQUIRE(c->type == HN_CS, "fmi3DoStep", "only for Co-Simulation");
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    HN_REQUIRE(communicationStepSize >= 0.0, "fmi3DoStep", "negative communication step");
    if (fabs(currentCommunicationPoint - c->m->s.t) > 1e-9 * (1.0 + fabs(c->m->s.t))) {
        hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3DoStep: currentCommunicationPoint %.17g differs from the FMU time %.17g",
                currentCommunicationPoint, c->m->s.t);
        return fmi3Error;
    }
    c->m->s.t = currentCommunicationPoint;
    if (hn_integrate(c->m, currentCommunicationPoint + communicationStepSize)) {
        if (lastSuccessfulTime) *lastSuccessfulTime = c->m->s.t;
        c->m->s.mode = M_ERROR;
        return fmi3Error;
    }
    if (lastSuccessfulTime) *lastSuccessfulTime = c->m->s.t;
    return fmi3OK;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime) {
    HN_CHECK(M_ANY, "fmi3ActivateModelPartition");
    (void)clockReference; (void)activationTime;
    hn_logf(c->m, HN_LOG_ERROR, "logStatusError", "fmi3ActivateModelPartition: Scheduled Execution is not supported");
    return fmi3Error;
}
