/* hydronet FMU core: model evaluation independent of the FMI version.
 *
 * The model is  xdot = f(t, x, z, p, u),  0 = g(t, x, z, p, u),  y = h(t, x, z, p, u).
 * The algebraic (torn) unknowns z are eliminated by a damped Newton iteration on the
 * generated residual and its Jacobian. Co-simulation integrates x with an embedded
 * L-stable Rosenbrock method (Rodas3, order 3 with an order-2 error estimate) that uses
 * the exact Jacobian of the reduced ODE.
 *
 * Discontinuities: the switching functions of the model (the arguments of its comparisons,
 * hydronet.fmu.events) are the event indicators of Model Exchange (hn_event_indicators). The
 * Co-Simulation integrator locates their zero crossings when the error test rejects a step across
 * one (a safeguarded secant/bisection on the step size) and ends the step just past the switching
 * surface; the next step starts on the new side. A discontinuity that no indicator announces is
 * crossed by accepting a step of the minimum size (HN_HFLOOR relative to t) with a warning instead
 * of aborting with "step size too small".
 *
 * Parameters stay tunable: the time events are the generated function breaks(p), evaluated
 * again whenever a parameter changes, and a parameter value is refused when it is outside its
 * declared range (hn_param_violation) or breaks a component constraint check(p)
 * (hn_check_constraints, whose message names owner.parameter).
 *
 * Part of hydronet; this file is a template copied into every exported FMU.
 */
#ifndef HN_CORE_H
#define HN_CORE_H

#include <stddef.h>
#include "hn_data.h"

#ifdef __cplusplus
extern "C" {
#endif

/* kinds of value references */
enum { HN_VR_INVALID = 0, HN_VR_STATE, HN_VR_DER, HN_VR_PARAM, HN_VR_INPUT, HN_VR_OUTPUT, HN_VR_TIME,
       HN_VR_INDICATOR };

/* log levels (mapped onto the FMI status of the wrapper) */
enum { HN_LOG_OK = 0, HN_LOG_WARNING = 1, HN_LOG_ERROR = 3 };

typedef void (*hn_log_fn)(void* env, int level, const char* category, const char* message);
typedef void* (*hn_calloc_fn)(size_t n, size_t size);
typedef void (*hn_free_fn)(void* ptr);

/* the part of an instance that makes up its state (copied by get/set FMU state) */
typedef struct {
    double t;
    double x[HN_NX_A];
    double z[HN_NZ_A];
    double p[HN_NP_A];
    double u[HN_NU_A];
    double h_prev;     /* last step size proposed by the CS integrator, 0 when none */
    double rtol;       /* relative tolerance of the CS integrator */
    int mode;          /* FMI state machine state, owned by the wrapper */
} hn_snapshot;

typedef struct {
    hn_snapshot s;
    /* caches, invalidated when t, x, p or u change */
    int z_ok, xdot_ok, y_ok;
    double xdot[HN_NX_A];
    double y[HN_NY_A];
    /* CasADi work space */
    const double* arg[HN_SZ_ARG];
    double* res[HN_SZ_RES];
    long long int iw[HN_SZ_IW];
    double w[HN_SZ_W];
    /* Newton work space (z) */
    double g[HN_NZ_A], gtry[HN_NZ_A], dz[HN_NZ_A], ztry[HN_NZ_A];
    double D[HN_NZ_A * HN_NZ_A];
    int pivz[HN_NZ_A];
    /* integrator work space (x) */
    double Fv[HN_NX_A * (HN_NX + 1)], Fz[HN_NX_A * HN_NZ_A], Gv[HN_NZ_A * (HN_NX + 1)];
    double J[HN_NX_A * (HN_NX + 1)];   /* total Jacobian [d xdot/dx, d xdot/dt] */
    double M[HN_NX_A * HN_NX_A];
    int pivx[HN_NX_A];
    double K[4][HN_NX_A];
    double xbase[HN_NX_A], zbase[HN_NZ_A], xnew[HN_NX_A], f0[HN_NX_A], err[HN_NX_A];
    /* event indicators: at the step start (e0), at trial points (e1, eL, eR) */
    double e0[HN_NIND_A], e1[HN_NIND_A], eL[HN_NIND_A], eR[HN_NIND_A];
    /* time events for the current parameters: sorted, distinct, finite; valid while bp_ok */
    double bp[HN_NBREAKS_A];
    int nbp, bp_ok;
    double ok[HN_NCHECK_A], shown[HN_NSHOW_A];
    /* statistics */
    long n_steps, n_rejected, n_newton_fail, n_events, n_forced;
    /* environment */
    hn_log_fn log;
    void* log_env;
    int log_on;
    hn_free_fn free_fn;
    char message[512];
} hn_model;

hn_model* hn_new(hn_calloc_fn calloc_fn, hn_free_fn free_fn, hn_log_fn log, void* log_env, int log_on);
void hn_delete(hn_model* m);
void hn_reset(hn_model* m);
void hn_invalidate(hn_model* m);

int hn_vr_kind(unsigned int vr, int* index);
const char* hn_vr_name(unsigned int vr);

int hn_solve_z(hn_model* m);
int hn_derivatives(hn_model* m);
int hn_outputs(hn_model* m);
int hn_get_real(hn_model* m, unsigned int vr, double* value);
int hn_set_real(hn_model* m, unsigned int vr, double value);
int hn_event_indicators(hn_model* m, double* e);
int hn_directional(hn_model* m, const double* dx, const double* du, double* dxdot, double* dy);
int hn_integrate(hn_model* m, double t_end);
double hn_next_breakpoint(hn_model* m, double t);
void hn_params_changed(hn_model* m);
int hn_param_violation(int i, double value, char* buf, size_t n);
int hn_check_constraints(hn_model* m, char* buf, size_t n);
void hn_format_value(char* buf, size_t n, double value, const char* fmt);

void hn_logf(hn_model* m, int level, const char* category, const char* fmt, ...);

#ifdef __cplusplus
}
#endif
#endif
