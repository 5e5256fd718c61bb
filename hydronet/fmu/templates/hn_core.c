/* hydronet FMU core: see hn_core.h. Part of hydronet; template copied into every FMU. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hn_core.h"
#include "hn_casadi.h"

#define HN_NEWTON_MAXIT 50
#define HN_NEWTON_TOL 1e-10
#define HN_MAX_SUBSTEPS 10000000L
/* smallest step the error test may ask for, relative to max(|t|, 1) [-]: a step of this size
 * that still fails the test is accepted with a warning (a discontinuity no indicator announces) */
#define HN_HFLOOR 1e-11
/* consecutive steps accepted that way before the integrator gives up (chattering) */
#define HN_MAX_FORCED 2000
/* event location: bracket width relative to max(|t|, 1) [-], and iterations */
#define HN_EVENT_TOL 1e-13
#define HN_EVENT_MAXIT 80
/* a located crossing is stepped over once it is this many HN_HFLOOR steps away; farther ones are
 * approached by halves (a step whose stages reach across the surface is polluted by h times the jump
 * of the right-hand side, so the step over it must be short) */
#define HN_EVENT_NEAR 16.0

typedef int (*hn_cfun)(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);

/* ------------------------------------------------------------------------------------------ */
/* logging                                                                                      */

void hn_logf(hn_model* m, int level, const char* category, const char* fmt, ...) {
    va_list ap;
    if (!m || !m->log) return;
    if (level == HN_LOG_OK && !m->log_on) return;
    va_start(ap, fmt);
    vsnprintf(m->message, sizeof(m->message), fmt, ap);
    va_end(ap);
    m->log(m->log_env, level, category, m->message);
}

/* ------------------------------------------------------------------------------------------ */
/* life cycle                                                                                   */

hn_model* hn_new(hn_calloc_fn calloc_fn, hn_free_fn free_fn, hn_log_fn log, void* log_env, int log_on) {
    hn_model* m = (hn_model*)calloc_fn(1, sizeof(hn_model));
    if (!m) return NULL;
    m->free_fn = free_fn;
    m->log = log;
    m->log_env = log_env;
    m->log_on = log_on;
    hn_reset(m);
    return m;
}

void hn_delete(hn_model* m) {
    if (m) m->free_fn(m);
}

void hn_reset(hn_model* m) {
    int i;
    int mode = m->s.mode;
    memset(&m->s, 0, sizeof(m->s));
    m->s.mode = mode;
    for (i = 0; i < HN_NX; i++) m->s.x[i] = hn_x_start[i];
    for (i = 0; i < HN_NZ; i++) m->s.z[i] = hn_z_guess[i];
    for (i = 0; i < HN_NP; i++) m->s.p[i] = hn_p_default[i];
    for (i = 0; i < HN_NU; i++) m->s.u[i] = hn_u_default[i];
    m->s.rtol = HN_DEFAULT_RTOL;
    m->n_steps = m->n_rejected = m->n_newton_fail = m->n_events = m->n_forced = 0;
    hn_params_changed(m);
}

void hn_params_changed(hn_model* m) {
    m->bp_ok = 0;
    hn_invalidate(m);
}

void hn_invalidate(hn_model* m) {
    m->z_ok = 0;
    m->xdot_ok = 0;
    m->y_ok = 0;
}

/* ------------------------------------------------------------------------------------------ */
/* value references                                                                             */

int hn_vr_kind(unsigned int vr, int* index) {
    if (vr < HN_VR_DER0) { *index = (int)(vr - HN_VR_X0); return HN_VR_STATE; }
    if (vr < HN_VR_P0) { *index = (int)(vr - HN_VR_DER0); return HN_VR_DER; }
    if (vr < HN_VR_U0) { *index = (int)(vr - HN_VR_P0); return HN_VR_PARAM; }
    if (vr < HN_VR_Y0) { *index = (int)(vr - HN_VR_U0); return HN_VR_INPUT; }
    if (vr < HN_VR_E0) { *index = (int)(vr - HN_VR_Y0); return HN_VR_OUTPUT; }
    if (vr < HN_VR_END) { *index = (int)(vr - HN_VR_E0); return HN_VR_INDICATOR; }
    if (vr == HN_VR_TIME_REF) { *index = 0; return HN_VR_TIME; }
    *index = -1;
    return HN_VR_INVALID;
}

const char* hn_vr_name(unsigned int vr) {
    if (vr < HN_VR_END) return hn_names[vr];
    if (vr == HN_VR_TIME_REF) return "time";
    return "?";
}

/* ------------------------------------------------------------------------------------------ */
/* dense LU with partial pivoting, column-major storage A[i + n*j]                              */

static int hn_lu(int n, double* A, int* piv) {
    int i, j, k;
    for (k = 0; k < n; k++) {
        int p = k;
        double amax = fabs(A[k + n * k]);
        for (i = k + 1; i < n; i++) {
            double a = fabs(A[i + n * k]);
            if (a > amax) { amax = a; p = i; }
        }
        piv[k] = p;
        if (!(amax > 0.0) || !isfinite(amax)) return -1;
        if (p != k) {
            for (j = 0; j < n; j++) {
                double tmp = A[k + n * j];
                A[k + n * j] = A[p + n * j];
                A[p + n * j] = tmp;
            }
        }
        {
            double inv = 1.0 / A[k + n * k];
            for (i = k + 1; i < n; i++) A[i + n * k] *= inv;
        }
        for (j = k + 1; j < n; j++) {
            double akj = A[k + n * j];
            if (akj != 0.0) {
                for (i = k + 1; i < n; i++) A[i + n * j] -= A[i + n * k] * akj;
            }
        }
    }
    return 0;
}

static void hn_lu_solve(int n, const double* LU, const int* piv, double* b) {
    int i, j;
    for (i = 0; i < n; i++) {
        if (piv[i] != i) { double tmp = b[i]; b[i] = b[piv[i]]; b[piv[i]] = tmp; }
    }
    for (j = 0; j < n; j++) {
        double bj = b[j];
        if (bj != 0.0) for (i = j + 1; i < n; i++) b[i] -= LU[i + n * j] * bj;
    }
    for (j = n - 1; j >= 0; j--) {
        b[j] /= LU[j + n * j];
        {
            double bj = b[j];
            if (bj != 0.0) for (i = 0; i < j; i++) b[i] -= LU[i + n * j] * bj;
        }
    }
}

static int hn_all_finite(int n, const double* v) {
    int i;
    for (i = 0; i < n; i++) if (!isfinite(v[i])) return 0;
    return 1;
}

/* ------------------------------------------------------------------------------------------ */
/* calls of the generated functions                                                             */

static int hn_call(hn_model* m, hn_cfun f, const double* z, double** out, int n_out) {
    int i;
    m->arg[0] = &m->s.t;
    m->arg[1] = m->s.x;
    m->arg[2] = z;
    m->arg[3] = m->s.p;
    m->arg[4] = m->s.u;
    for (i = 0; i < n_out; i++) m->res[i] = out[i];
    return f(m->arg, m->res, m->iw, m->w, 0);
}

#if HN_NZ > 0
static int hn_residual(hn_model* m, const double* z, double* g, double* D) {
    if (D) {
        double* out[2];
        out[0] = g;
        out[1] = D;
        return hn_call(m, HN_FUN_ALGJAC, z, out, 2);
    } else {
        double* out[1];
        out[0] = g;
        return hn_call(m, HN_FUN_ALG, z, out, 1);
    }
}

static double hn_norm2(int n, const double* v) {
    double s = 0.0;
    int i;
    for (i = 0; i < n; i++) s += v[i] * v[i];
    return sqrt(s);
}

/* damped Newton on g(z) = 0, starting from and overwriting z; 0 on success */
static int hn_newton(hn_model* m, double* z) {
    int it, i, ls;
    for (it = 0; it < HN_NEWTON_MAXIT; it++) {
        double gnorm, lambda = 1.0;
        int converged = 1, accepted = 0;
        if (hn_residual(m, z, m->g, m->D)) return -1;
        if (!hn_all_finite(HN_NZ, m->g) || !hn_all_finite(HN_NZ * HN_NZ, m->D)) return -1;
        gnorm = hn_norm2(HN_NZ, m->g);
        if (hn_lu(HN_NZ, m->D, m->pivz)) return -1;
        for (i = 0; i < HN_NZ; i++) m->dz[i] = -m->g[i];
        hn_lu_solve(HN_NZ, m->D, m->pivz, m->dz);
        if (!hn_all_finite(HN_NZ, m->dz)) return -1;
        for (i = 0; i < HN_NZ; i++) {
            if (fabs(m->dz[i]) > HN_NEWTON_TOL * (fabs(z[i]) + hn_z_nominal[i])) converged = 0;
        }
        if (converged || gnorm == 0.0) {
            for (i = 0; i < HN_NZ; i++) z[i] += m->dz[i];
            return 0;
        }
        for (ls = 0; ls < 30; ls++) {
            for (i = 0; i < HN_NZ; i++) m->ztry[i] = z[i] + lambda * m->dz[i];
            if (hn_residual(m, m->ztry, m->gtry, NULL) == 0 && hn_all_finite(HN_NZ, m->gtry) &&
                hn_norm2(HN_NZ, m->gtry) <= (1.0 - 1e-4 * lambda) * gnorm) {
                accepted = 1;
                break;
            }
            lambda *= 0.5;
        }
        if (!accepted) {
            /* no decrease (rounding level residual): take the full step if it is finite */
            for (i = 0; i < HN_NZ; i++) m->ztry[i] = z[i] + m->dz[i];
            if (hn_residual(m, m->ztry, m->gtry, NULL) || !hn_all_finite(HN_NZ, m->gtry)) return -1;
        }
        for (i = 0; i < HN_NZ; i++) z[i] = m->ztry[i];
    }
    return -1;
}
#endif

int hn_solve_z(hn_model* m) {
#if HN_NZ > 0
    int i;
    double zsave[HN_NZ_A];
    if (m->z_ok) return 0;
    for (i = 0; i < HN_NZ; i++) zsave[i] = m->s.z[i];
    if (hn_newton(m, m->s.z) == 0) { m->z_ok = 1; return 0; }
    /* second try from the first guess */
    for (i = 0; i < HN_NZ; i++) m->s.z[i] = hn_z_guess[i];
    if (hn_newton(m, m->s.z) == 0) { m->z_ok = 1; return 0; }
    for (i = 0; i < HN_NZ; i++) m->s.z[i] = zsave[i];
    m->n_newton_fail++;
    return -1;
#else
    m->z_ok = 1;
    return 0;
#endif
}

int hn_derivatives(hn_model* m) {
    double* out[1];
    if (m->xdot_ok) return 0;
    if (hn_solve_z(m)) {
        hn_logf(m, HN_LOG_ERROR, "logStatusError",
                "algebraic loop (%s) did not converge at t = %g", HN_LOOP_NAMES, m->s.t);
        return -1;
    }
    out[0] = m->xdot;
    if (hn_call(m, HN_FUN_ODE, m->s.z, out, 1) || !hn_all_finite(HN_NX, m->xdot)) {
        hn_logf(m, HN_LOG_ERROR, "logStatusError", "state derivatives are not finite at t = %g", m->s.t);
        return -1;
    }
    m->xdot_ok = 1;
    return 0;
}

int hn_outputs(hn_model* m) {
    double* out[1];
    if (m->y_ok) return 0;
    if (hn_solve_z(m)) {
        hn_logf(m, HN_LOG_ERROR, "logStatusError",
                "algebraic loop (%s) did not converge at t = %g", HN_LOOP_NAMES, m->s.t);
        return -1;
    }
    out[0] = m->y;
    if (hn_call(m, HN_FUN_OUT, m->s.z, out, 1)) return -1;
    m->y_ok = 1;
    return 0;
}

int hn_get_real(hn_model* m, unsigned int vr, double* value) {
    int i;
    switch (hn_vr_kind(vr, &i)) {
    case HN_VR_STATE: *value = m->s.x[i]; return 0;
    case HN_VR_DER: if (hn_derivatives(m)) return -1; *value = m->xdot[i]; return 0;
    case HN_VR_PARAM: *value = m->s.p[i]; return 0;
    case HN_VR_INPUT: *value = m->s.u[i]; return 0;
    case HN_VR_OUTPUT: if (hn_outputs(m)) return -1; *value = m->y[i]; return 0;
    case HN_VR_TIME: *value = m->s.t; return 0;
    case HN_VR_INDICATOR: {
        double e[HN_NIND_A];
        if (hn_event_indicators(m, e)) return -1;
        *value = e[i];
        return 0;
    }
    default: return -2;
    }
}

int hn_set_real(hn_model* m, unsigned int vr, double value) {
    int i;
    switch (hn_vr_kind(vr, &i)) {
    case HN_VR_STATE: if (m->s.x[i] != value) { m->s.x[i] = value; hn_invalidate(m); } return 0;
    case HN_VR_PARAM: if (m->s.p[i] != value) { m->s.p[i] = value; hn_params_changed(m); } return 0;
    case HN_VR_INPUT: if (m->s.u[i] != value) { m->s.u[i] = value; hn_invalidate(m); } return 0;
    case HN_VR_DER:
    case HN_VR_OUTPUT:
    case HN_VR_INDICATOR:
    case HN_VR_TIME: return -3; /* calculated, cannot be set */
    default: return -2;
    }
}

/* ------------------------------------------------------------------------------------------ */
/* event indicators: the switching functions e(t, x, z, p, u) of the model                     */

/* e at the current point (z solved); 0 on success */
int hn_event_indicators(hn_model* m, double* e) {
#if HN_NIND > 0
    double* out[1];
    if (hn_solve_z(m)) {
        hn_logf(m, HN_LOG_ERROR, "logStatusError",
                "algebraic loop (%s) did not converge at t = %g", HN_LOOP_NAMES, m->s.t);
        return -1;
    }
    out[0] = e;
    if (hn_call(m, HN_FUN_IND, m->s.z, out, 1) || !hn_all_finite(HN_NIND, e)) {
        hn_logf(m, HN_LOG_ERROR, "logStatusError", "event indicators are not finite at t = %g", m->s.t);
        return -1;
    }
#else
    (void)m; (void)e;
#endif
    return 0;
}

/* ------------------------------------------------------------------------------------------ */
/* directional derivatives of (xdot, y) with respect to (x, u), z eliminated                   */

int hn_directional(hn_model* m, const double* dx, const double* du, double* dxdot, double* dy) {
    static const double zero[HN_NZ_A] = {0.0};
    double dz[HN_NZ_A];
    double dg[HN_NZ_A];
    double* out[3];
    int i;
    if (hn_solve_z(m)) return -1;
    for (i = 0; i < HN_NZ_A; i++) dz[i] = 0.0;
    m->arg[5] = dx;
    m->arg[7] = du;
#if HN_NZ > 0
    m->arg[6] = zero;
    out[0] = dg; out[1] = dxdot; out[2] = dy;
    if (hn_call(m, HN_FUN_DIR, m->s.z, out, 3)) return -1;
    /* dz = -(dg/dz)^-1 (dg/dx dx + dg/du du) */
    {
        double* outj[2];
        outj[0] = m->g; outj[1] = m->D;
        if (hn_call(m, HN_FUN_ALGJAC, m->s.z, outj, 2)) return -1;
        if (hn_lu(HN_NZ, m->D, m->pivz)) return -1;
        for (i = 0; i < HN_NZ; i++) dz[i] = -dg[i];
        hn_lu_solve(HN_NZ, m->D, m->pivz, dz);
    }
    m->arg[5] = dx;
    m->arg[7] = du;
#else
    (void)zero;
#endif
    m->arg[6] = dz;
    out[0] = dg; out[1] = dxdot; out[2] = dy;
    /* hn_call resets arg[0..4] only */
    return hn_call(m, HN_FUN_DIR, m->s.z, out, 3);
}

/* ------------------------------------------------------------------------------------------ */
/* parameters: ranges, component constraints, time events (functions of p)                    */

/* 1 (and why in buf) when value is outside the declared range of parameter i, as Parameter.violation */
int hn_param_violation(int i, double value, char* buf, size_t n) {
    char v[40];
    hn_format_value(v, sizeof(v), value, "");
    if (!isfinite(value)) { snprintf(buf, n, "must be finite, got %s", v); return 1; }
    if (hn_p_positive[i] && !(value > 0.0)) { snprintf(buf, n, "must be > 0, got %s", v); return 1; }
    if (value < hn_p_min[i]) {
        char b[40];
        hn_format_value(b, sizeof(b), hn_p_min[i], "");
        snprintf(buf, n, "must be >= %s, got %s", b, v);
        return 1;
    }
    if (value > hn_p_max[i]) {
        char b[40];
        hn_format_value(b, sizeof(b), hn_p_max[i], "");
        snprintf(buf, n, "must be <= %s, got %s", b, v);
        return 1;
    }
    return 0;
}

/* a number as Python's repr would write it (the shortest of %.15g..%.17g that reads back), or fmt */
void hn_format_value(char* buf, size_t n, double value, const char* fmt) {
    int digits;
    if (fmt && fmt[0]) { snprintf(buf, n, fmt, value); return; }
    if (!isfinite(value)) { snprintf(buf, n, isnan(value) ? "nan" : (value > 0 ? "inf" : "-inf")); return; }
    for (digits = 15; digits <= 17; digits++) {
        snprintf(buf, n, "%.*g", digits, value);
        if (strtod(buf, NULL) == value) break;
    }
    if (!strpbrk(buf, ".eEn") && strlen(buf) + 2 < n) strcat(buf, ".0");
}

static int hn_call_p(hn_model* m, hn_cfun f, const double* p, double* out) {
    m->arg[0] = p;
    m->res[0] = out;
    return f(m->arg, m->res, m->iw, m->w, 0);
}

/* 0 when every component constraint holds for the current parameters; else -1 and the message of
 * the first violated one (owner.parameter: why) in buf */
int hn_check_constraints(hn_model* m, char* buf, size_t n) {
#if HN_NCHECK > 0
    int k;
    if (hn_call_p(m, HN_FUN_CHECK, m->s.p, m->ok)) { snprintf(buf, n, "the constraint check failed"); return -1; }
    for (k = 0; k < HN_NCHECK; k++) {
        if (m->ok[k] == 0.0) {
#if HN_NSHOW > 0
            if (hn_call_p(m, HN_FUN_SHOW, m->s.p, m->shown)) { int j; for (j = 0; j < HN_NSHOW; j++) m->shown[j] = NAN; }
#endif
            hn_constraint_text(k, m->s.p, m->shown, buf, n);
            return -1;
        }
    }
#else
    (void)m; (void)buf; (void)n;
#endif
    return 0;
}

/* the time events breaks(p): non-finite ones dropped, sorted, duplicates removed */
static void hn_update_breakpoints(hn_model* m) {
#if HN_NBREAKS > 0
    double raw[HN_NBREAKS];
    int i, j, n = 0;
    m->nbp = 0;
    m->bp_ok = 1;
    if (hn_call_p(m, HN_FUN_BREAKS, m->s.p, raw)) {
        hn_logf(m, HN_LOG_WARNING, "logStatusError", "the event times could not be evaluated; no time events");
        return;
    }
    for (i = 0; i < HN_NBREAKS; i++) {
        double b = raw[i];
        if (!isfinite(b)) continue;
        for (j = n; j > 0 && m->bp[j - 1] > b; j--) m->bp[j] = m->bp[j - 1];   /* insertion sort */
        m->bp[j] = b;
        n++;
    }
    m->nbp = 0;
    for (i = 0; i < n; i++) {
        if (m->nbp == 0 || m->bp[i] != m->bp[m->nbp - 1]) m->bp[m->nbp++] = m->bp[i];
    }
#else
    m->nbp = 0;
    m->bp_ok = 1;
#endif
}

/* the first time event after t for the current parameters, INFINITY when none */
double hn_next_breakpoint(hn_model* m, double t) {
    int i;
    if (!m->bp_ok) hn_update_breakpoints(m);
    for (i = 0; i < m->nbp; i++) {
        if (m->bp[i] > t + 1e-12 * fabs(t) + 1e-14) return m->bp[i];
    }
    return INFINITY;
}

/* ------------------------------------------------------------------------------------------ */
/* co-simulation: Rodas3 (Sandu et al. 1997), stiffly accurate, L-stable                        */

static const double hn_ros_a[6] = {0.0, 2.0, 0.0, 2.0, 0.0, 1.0};   /* a21 a31 a32 a41 a42 a43 */
static const double hn_ros_c[6] = {4.0, 1.0, -1.0, 1.0, -1.0, -8.0 / 3.0};
static const double hn_ros_m[4] = {2.0, 0.0, 1.0, 1.0};
static const double hn_ros_alpha[4] = {0.0, 0.0, 1.0, 1.0};
static const double hn_ros_gamma[4] = {0.5, 1.5, 0.0, 0.0};

/* set (t, x), solve z and evaluate xdot into f; 0 on success */
static int hn_rhs_at(hn_model* m, double t, const double* x, double* f) {
    int i;
    m->s.t = t;
    for (i = 0; i < HN_NX; i++) m->s.x[i] = x[i];
    hn_invalidate(m);
    if (hn_solve_z(m)) return -1;
    {
        double* out[1];
        out[0] = f;
        if (hn_call(m, HN_FUN_ODE, m->s.z, out, 1)) return -1;
    }
    return hn_all_finite(HN_NX, f) ? 0 : -1;
}

/* total Jacobian of the reduced ODE at the current point, [df/dx, df/dt] into m->J */
static int hn_jacobian(hn_model* m) {
    int i, j;
    double* out[4];
    const int nv = HN_NX + 1;
    out[0] = m->Fv; out[1] = m->Fz; out[2] = m->Gv; out[3] = m->D;
    if (hn_call(m, HN_FUN_JAC, m->s.z, out, 4)) return -1;
    for (i = 0; i < HN_NX * nv; i++) m->J[i] = m->Fv[i];
#if HN_NZ > 0
    if (hn_lu(HN_NZ, m->D, m->pivz)) return -1;
    for (j = 0; j < nv; j++) {
        double* col = m->Gv + HN_NZ * j;   /* becomes D^-1 Gv[:, j] */
        int k;
        hn_lu_solve(HN_NZ, m->D, m->pivz, col);
        for (k = 0; k < HN_NZ; k++) {
            double c = col[k];
            if (c != 0.0) for (i = 0; i < HN_NX; i++) m->J[i + HN_NX * j] -= m->Fz[i + HN_NX * k] * c;
        }
    }
#else
    (void)j;
#endif
    return hn_all_finite(HN_NX * nv, m->J) ? 0 : -1;
}

static double hn_wnorm(hn_model* m, const double* v, const double* x1, const double* x2) {
    double s = 0.0;
    int i;
    const double rtol = m->s.rtol;
    for (i = 0; i < HN_NX; i++) {
        double a = fabs(x1[i]), b = x2 ? fabs(x2[i]) : 0.0;
        double sc = rtol * hn_x_nominal[i] + rtol * (a > b ? a : b);
        double e = v[i] / sc;
        s += e * e;
    }
    return HN_NX > 0 ? sqrt(s / HN_NX) : 0.0;
}

/* one Rodas3 step of size h from (t, xbase), with f0 = f(t, xbase) and J at that point: the
 * solution into xnew, the local error estimate into err and its weighted norm into *errn;
 * 0 on success, -1 when an evaluation or the linear solve failed */
static int hn_ros_step(hn_model* m, double t, double h, double* errn) {
    const int n = HN_NX;
    const double gam = hn_ros_gamma[0];
    int i, j, st;
    for (i = 0; i < HN_NZ; i++) m->s.z[i] = m->zbase[i];   /* Newton starts of the stages */
    /* iteration matrix M = I/(h gamma) - J */
    for (j = 0; j < n; j++) {
        for (i = 0; i < n; i++) m->M[i + n * j] = -m->J[i + n * j];
        m->M[j + n * j] += 1.0 / (h * gam);
    }
    if (hn_lu(n, m->M, m->pivx)) return -1;
    for (st = 0; st < 4; st++) {
        double* Ks = m->K[st];
        if (st == 0) {
            for (i = 0; i < n; i++) Ks[i] = m->f0[i];
        } else {
            int k0 = st * (st - 1) / 2;
            for (i = 0; i < n; i++) {
                double xi = m->xbase[i];
                for (j = 0; j < st; j++) xi += hn_ros_a[k0 + j] * m->K[j][i];
                m->xnew[i] = xi;
            }
            if (hn_rhs_at(m, t + hn_ros_alpha[st] * h, m->xnew, Ks)) return -1;
            for (i = 0; i < n; i++) {
                double v = Ks[i];
                for (j = 0; j < st; j++) v += hn_ros_c[k0 + j] / h * m->K[j][i];
                Ks[i] = v;
            }
        }
        if (hn_ros_gamma[st] != 0.0) {
            for (i = 0; i < n; i++) Ks[i] += h * hn_ros_gamma[st] * m->J[i + n * n];
        }
        hn_lu_solve(n, m->M, m->pivx, Ks);
        if (!hn_all_finite(n, Ks)) return -1;
    }
    for (i = 0; i < n; i++) {
        double xi = m->xbase[i];
        for (j = 0; j < 4; j++) xi += hn_ros_m[j] * m->K[j][i];
        m->xnew[i] = xi;
        m->err[i] = m->K[3][i];
    }
    *errn = hn_wnorm(m, m->err, m->xbase, m->xnew);
    return isfinite(*errn) ? 0 : -1;
}

#if HN_NIND > 0
/* event indicators at (t, x), z solved there; 0 on success */
static int hn_ind_at(hn_model* m, double t, const double* x, double* e) {
    double* out[1];
    int i;
    m->s.t = t;
    for (i = 0; i < HN_NX; i++) m->s.x[i] = x[i];
    hn_invalidate(m);
    if (hn_solve_z(m)) return -1;
    out[0] = e;
    if (hn_call(m, HN_FUN_IND, m->s.z, out, 1)) return -1;
    return hn_all_finite(HN_NIND, e) ? 0 : -1;
}

/* 1 when an indicator that is non-zero in a has the opposite sign or is zero in b */
static int hn_crossed(const double* a, const double* b) {
    int i;
    for (i = 0; i < HN_NIND; i++) {
        if ((a[i] > 0.0 && b[i] <= 0.0) || (a[i] < 0.0 && b[i] >= 0.0)) return 1;
    }
    return 0;
}

/* The step of size hR from (t, xbase) crosses a switching surface (indicators m->eR against m->e0).
 * Shrink the bracket [hL, hR] around the first crossing by a safeguarded secant (every third try a
 * bisection) on Rodas3 steps from xbase to the width max(tol, rel * hL), and return the step size
 * just past the surface. */
static double hn_locate(hn_model* m, double t, double hR, double rel) {
    double hL = 0.0, errn;
    const double tol = HN_EVENT_TOL * (fabs(t) > 1.0 ? fabs(t) : 1.0);
    int it, i;
    for (i = 0; i < HN_NIND; i++) m->eL[i] = m->e0[i];
    for (it = 0; it < HN_EVENT_MAXIT && hR - hL > tol && hR - hL > rel * hL; it++) {
        double theta = 1.0, hT;
        for (i = 0; i < HN_NIND; i++) {
            double a = m->eL[i], b = m->eR[i];
            if (((a > 0.0 && b <= 0.0) || (a < 0.0 && b >= 0.0)) && a != b) {
                double th = a / (a - b);
                if (th < theta) theta = th;
            }
        }
        if (it % 3 == 2 || !(theta > 0.0 && theta < 1.0)) theta = 0.5;
        if (theta < 0.02) theta = 0.02;
        if (theta > 0.98) theta = 0.98;
        hT = hL + theta * (hR - hL);
        if (hn_ros_step(m, t, hT, &errn) || hn_ind_at(m, t + hT, m->xnew, m->e1)) {
            hR = hT;   /* cannot evaluate there: keep the part before it */
            continue;
        }
        if (hn_crossed(m->e0, m->e1)) {
            hR = hT;
            for (i = 0; i < HN_NIND; i++) m->eR[i] = m->e1[i];
        } else {
            hL = hT;
            for (i = 0; i < HN_NIND; i++) m->eL[i] = m->e1[i];
        }
    }
    return hR;
}
#endif

int hn_integrate(hn_model* m, double t_end) {
#if HN_NX == 0
    m->s.t = t_end;
    hn_invalidate(m);
    return 0;
#else
    const int n = HN_NX;
    double t = m->s.t;
    double h = m->s.h_prev;
    int jac_ok = 0, e0_ok = 0, i, forced_run = 0, warned = 0;
    long nsub = 0;
    double hmin;

    if (t_end <= t) return 0;
    for (i = 0; i < n; i++) m->xbase[i] = m->s.x[i];
    if (hn_rhs_at(m, t, m->xbase, m->f0)) {
        hn_logf(m, HN_LOG_ERROR, "logStatusError", "right-hand side failed at t = %g (%s)", t, HN_LOOP_NAMES);
        return -1;
    }
    for (i = 0; i < HN_NZ; i++) m->zbase[i] = m->s.z[i];
    if (!(h > 0.0)) {
        double d0 = hn_wnorm(m, m->xbase, m->xbase, NULL), d1 = hn_wnorm(m, m->f0, m->xbase, NULL);
        h = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
        if (h > t_end - t) h = t_end - t;
    }
    while (t < t_end) {
        double hstep, t_stop = t_end, bp = hn_next_breakpoint(m, t), errn = 0.0, fac, hfloor;
        int failed = 0, forced = 0, located = 0;
        if (bp < t_stop) t_stop = bp;
        hmin = 1e-14 * (fabs(t) > 1.0 ? fabs(t) : 1.0);
        hfloor = HN_HFLOOR * (fabs(t) > 1.0 ? fabs(t) : 1.0);
        hstep = h;
        if (t + hstep >= t_stop || t + 1.05 * hstep >= t_stop) hstep = t_stop - t;
        if (++nsub > HN_MAX_SUBSTEPS) {
            hn_logf(m, HN_LOG_ERROR, "logStatusError", "too many integrator steps before t = %g", t_end);
            goto fail;
        }
        if (!jac_ok) {
            /* Jacobian at (t, xbase): m->s holds that point after hn_rhs_at */
            if (hn_jacobian(m)) {
                hn_logf(m, HN_LOG_ERROR, "logStatusError", "Jacobian failed at t = %g", t);
                goto fail;
            }
            jac_ok = 1;
        }
        if (hn_ros_step(m, t, hstep, &errn)) failed = 1;
#if HN_NIND > 0
        /* a rejected step across a switching surface: end it just past the surface */
        if (!failed && errn > 1.0) {
            if (!e0_ok) {
                if (hn_ind_at(m, t, m->xbase, m->e0) == 0) e0_ok = 1;
            }
            if (e0_ok && hn_ind_at(m, t + hstep, m->xnew, m->eR) == 0 && hn_crossed(m->e0, m->eR)) {
                double hev = hn_locate(m, t, hstep, 0.1);
                if (hev <= HN_EVENT_NEAR * hfloor) {
                    /* close: step just past the surface. The jump of the right-hand side over this
                     * short step is below the tolerance in the states' scale, though the error norm
                     * can overweight it (a state crossing zero there has the weight rtol * nominal). */
                    hev = hn_locate(m, t, hev, 0.0);
                    hstep = hev;
                    if (hn_ros_step(m, t, hev, &errn)) failed = 1;
                    else located = 1;
                } else if (hev < hstep) {
                    /* far: a step to half way, accepted or rejected by the error test as any other */
                    hstep = 0.5 * hev;
                    if (hn_ros_step(m, t, hstep, &errn)) failed = 1;
                }
            }
        }
#else
        (void)e0_ok; (void)located;
#endif
        if (failed) {
            m->n_rejected++;
            h = 0.25 * hstep;
            for (i = 0; i < HN_NZ; i++) m->s.z[i] = m->zbase[i];
            if (h < hmin) {
                hn_logf(m, HN_LOG_ERROR, "logStatusError",
                        "step size too small at t = %.17g (right-hand side or linear solve failed)", t);
                goto fail;
            }
            continue;
        }
        fac = errn > 0.0 ? 0.9 * pow(errn, -1.0 / 3.0) : 5.0;
        if (fac > 5.0) fac = 5.0;
        if (fac < 0.2) fac = 0.2;
        if (errn > 1.0 && hstep <= hfloor * 1.000001 && !located) {
            /* the error test asks for steps below the floor: a discontinuity no indicator announces */
            forced = 1;
            m->n_forced++;
            if (++forced_run > HN_MAX_FORCED) {
                hn_logf(m, HN_LOG_ERROR, "logStatusError",
                        "step size too small at t = %.17g: %d steps of %.3g s in a row failed the error test "
                        "(a right-hand side that switches back and forth, chattering)", t, HN_MAX_FORCED, hstep);
                goto fail;
            }
            if (!warned) {
                hn_logf(m, HN_LOG_WARNING, "logStatusWarning",
                        "t = %.17g: a discontinuity of the right-hand side that no event indicator announces; "
                        "a step of %.3g s is accepted with an error %.3g times the tolerance", t, hstep, errn);
                warned = 1;
            }
        }
        if (errn <= 1.0 || forced || located) {
            /* accept; m->s.z holds the stage-4 z, a good start for the new point */
            double h_old = h;
            if (!forced) forced_run = 0;
            t = (hstep == t_stop - t) ? t_stop : t + hstep;
            for (i = 0; i < n; i++) m->xbase[i] = m->xnew[i];
            if (hn_rhs_at(m, t, m->xbase, m->f0)) {
                hn_logf(m, HN_LOG_ERROR, "logStatusError", "right-hand side failed at t = %g", t);
                goto fail;
            }
            for (i = 0; i < HN_NZ; i++) m->zbase[i] = m->s.z[i];
            m->n_steps++;
            jac_ok = 0;
            e0_ok = 0;
            if (located) {
                /* past the surface: go on with a short step; the error test lets it grow */
                m->n_events++;
                h = hstep > 1e-3 * h_old ? hstep : 1e-3 * h_old;
            } else if (forced) {
                h = hfloor * 4.0;
            } else if (hstep < h) {
                /* a step clipped at t_stop does not shrink the proposal unless its error says so */
                double hn = hstep * fac;
                h = fac >= 1.0 ? (hn > h ? (hn < 5.0 * h ? hn : 5.0 * h) : h) : hn;
            } else {
                h = hstep * fac;
            }
            if (t == bp && h > hstep && !located) h = hstep;
        } else {
            m->n_rejected++;
            h = hstep * fac;
            if (h < hfloor) h = hfloor;
            for (i = 0; i < HN_NZ; i++) m->s.z[i] = m->zbase[i];
        }
    }
    m->s.t = t_end;
    for (i = 0; i < n; i++) m->s.x[i] = m->xbase[i];
    for (i = 0; i < HN_NZ; i++) m->s.z[i] = m->zbase[i];
    m->s.h_prev = h;
    hn_invalidate(m);
    m->z_ok = 1;     /* z was solved at (t_end, x) by the last hn_rhs_at */
    for (i = 0; i < n; i++) m->xdot[i] = m->f0[i];
    m->xdot_ok = 1;
    return 0;
fail:
    /* leave the instance at the last accepted point */
    m->s.t = t;
    for (i = 0; i < n; i++) m->s.x[i] = m->xbase[i];
    for (i = 0; i < HN_NZ; i++) m->s.z[i] = m->zbase[i];
    hn_invalidate(m);
    return -1;
#endif
}
