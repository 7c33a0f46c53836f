/*
 * railval_core.c - model-independent part of railval's example FMUs: variable access,
 * the model-exchange bookkeeping and a fixed-step RK4 integrator for Co-Simulation.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "railval_fmu.h"

void rv_log(RvInstance *m, RvStatus status, const char *category, const char *fmt, ...)
{
    char message[1024];
    va_list args;
    if (!m || !m->logger) return;
    if (!m->logging_on && status < RV_WARNING) return;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    m->logger(m, status, category, message);
}

RvInstance *rv_instantiate(const char *name, const char *token, int is_cosimulation,
                           int logging_on, RvLogger logger, void *environment)
{
    RvInstance *m = (RvInstance *)calloc(1, sizeof(RvInstance));
    if (!m) return NULL;
    m->logger = logger;
    m->environment = environment;
    m->logging_on = logging_on;
    m->is_cosimulation = is_cosimulation;
    snprintf(m->instance_name, sizeof m->instance_name, "%s", name ? name : "");
    if (!token || strcmp(token, MODEL_GUID) != 0) {
        rv_log(m, RV_ERROR, "logStatusError",
               "%s: GUID/instantiation token '%s' does not match the binary's '%s'",
               MODEL_IDENTIFIER_STRING, token ? token : "(null)", MODEL_GUID);
        free(m);
        return NULL;
    }
    rv_reset(m);
    return m;
}

void rv_free(RvInstance *m)
{
    if (!m) return;
    model_free(m);
    free(m);
}

void rv_reset(RvInstance *m)
{
    model_free(m); /* model data is rebuilt at the next initialisation */
    m->time = 0.0;
    m->mode = RV_INSTANTIATED;
    m->u_prev_valid = 0;
    m->terminate = 0;
    memset(m->r, 0, sizeof m->r);
    model_set_start_values(m);
    m->dirty = 1;
}

static void evaluate(RvInstance *m)
{
    if (m->dirty) {
#if MODEL_VR_TIME >= 0
        m->r[MODEL_VR_TIME] = m->time;
#endif
        model_evaluate(m);
        m->dirty = 0;
    }
}

static RvStatus check_vr(RvInstance *m, const unsigned int vr[], size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= MODEL_N_REALS) {
            rv_log(m, RV_ERROR, "logStatusError", "unknown value reference %u", vr[i]);
            return RV_ERROR;
        }
    }
    return RV_OK;
}

RvStatus rv_exit_initialization(RvInstance *m)
{
    if (model_initialize(m) != 0) {
        rv_log(m, RV_ERROR, "logStatusError", "initialisation failed");
        return RV_ERROR;
    }
    m->dirty = 1;
    evaluate(m);
#if MODEL_N_EVENT_INDICATORS > 0
    model_event_indicators(m, m->z);
#endif
    m->mode = m->is_cosimulation ? RV_STEP : RV_EVENT;
    return RV_OK;
}

RvStatus rv_get_real(RvInstance *m, const unsigned int vr[], size_t n, double value[])
{
    size_t i;
    if (check_vr(m, vr, n) != RV_OK) return RV_ERROR;
    if (m->mode != RV_INSTANTIATED) evaluate(m);
    for (i = 0; i < n; i++) value[i] = m->r[vr[i]];
    return RV_OK;
}

RvStatus rv_set_real(RvInstance *m, const unsigned int vr[], size_t n, const double value[])
{
    size_t i;
    if (check_vr(m, vr, n) != RV_OK) return RV_ERROR;
    for (i = 0; i < n; i++) {
#if MODEL_N_SMOOTH_INPUTS > 0
        if (m->is_cosimulation && m->u_prev_valid) {
            int k, smooth = 0;
            for (k = 0; k < MODEL_N_SMOOTH_INPUTS; k++) {
                if (model_smooth_input_vr[k] == vr[i]) {
                    m->u_next[k] = value[i]; /* for the next step (see railval_fmu.h) */
                    smooth = 1;
                    break;
                }
            }
            if (smooth) continue;
        }
#endif
        m->r[vr[i]] = value[i];
    }
    m->dirty = 1;
    return RV_OK;
}

RvStatus rv_set_time(RvInstance *m, double time)
{
    m->time = time;
    m->dirty = 1;
    return RV_OK;
}

RvStatus rv_set_states(RvInstance *m, const double x[], size_t n)
{
    size_t i;
    if (n != MODEL_N_STATES) return RV_ERROR;
    for (i = 0; i < n; i++) m->r[model_state_vr[i]] = x[i];
    m->dirty = 1;
    return RV_OK;
}

RvStatus rv_get_states(RvInstance *m, double x[], size_t n)
{
    size_t i;
    if (n != MODEL_N_STATES) return RV_ERROR;
    for (i = 0; i < n; i++) x[i] = m->r[model_state_vr[i]];
    return RV_OK;
}

RvStatus rv_get_derivatives(RvInstance *m, double dx[], size_t n)
{
    size_t i;
    if (n != MODEL_N_STATES) return RV_ERROR;
    evaluate(m);
    for (i = 0; i < n; i++) {
        dx[i] = m->r[model_derivative_vr[i]];
        if (!isfinite(dx[i])) {
            rv_log(m, RV_ERROR, "logStatusError",
                   "derivative of state %u is not finite at t = %g s", model_state_vr[i],
                   m->time);
            return RV_ERROR;
        }
    }
    return RV_OK;
}

RvStatus rv_get_event_indicators(RvInstance *m, double z[], size_t n)
{
    if (n != MODEL_N_EVENT_INDICATORS) return RV_ERROR;
#if MODEL_N_EVENT_INDICATORS > 0
    evaluate(m);
    model_event_indicators(m, z);
#else
    (void)m; (void)z;
#endif
    return RV_OK;
}

RvStatus rv_get_nominals(RvInstance *m, double nominals[], size_t n)
{
    size_t i;
    (void)m;
    if (n != MODEL_N_STATES) return RV_ERROR;
    for (i = 0; i < n; i++) nominals[i] = 1.0;
    return RV_OK;
}

RvStatus rv_event_update(RvInstance *m, int *states_changed)
{
    evaluate(m);
    *states_changed = model_event_update(m);
    m->dirty = 1;
    evaluate(m);
#if MODEL_N_EVENT_INDICATORS > 0
    model_event_indicators(m, m->z);
#endif
    return RV_OK;
}

#if MODEL_N_SMOOTH_INPUTS > 0
static void set_ramp(RvInstance *m, double frac)
{
    int i;
    for (i = 0; i < MODEL_N_SMOOTH_INPUTS; i++)
        m->r[model_smooth_input_vr[i]] = m->ramp_a[i] + frac * (m->ramp_b[i] - m->ramp_a[i]);
    m->dirty = 1;
}
/* the smoothed inputs over one sub-step: from fraction f0 to f1 of the communication step */
static void smooth_inputs(RvInstance *m, const double *u_new, double f0, double f1, double h)
{
    int i;
    (void)h;
    for (i = 0; i < MODEL_N_SMOOTH_INPUTS; i++) {
        double d = u_new[i] - m->u_prev[i];
        m->ramp_a[i] = m->u_prev[i] + f0 * d;
        m->ramp_b[i] = m->u_prev[i] + f1 * d;
    }
    m->ramp_on = 1;
}
#define RAMP(m, frac) do { if ((m)->ramp_on) set_ramp(m, frac); } while (0)
#else
#define RAMP(m, frac) do { } while (0)
#endif

int rv_next_time_event(RvInstance *m, double *time)
{
#if MODEL_HAS_TIME_EVENTS
    double t = model_next_time_event(m);
    if (t >= 0.0) {
        *time = t;
        return 1;
    }
#else
    (void)m;
#endif
    *time = 0.0;
    return 0;
}

/* One classical Runge-Kutta step of size h; inputs are held over the step (or ramped,
   see MODEL_N_SMOOTH_INPUTS). */
static void rk4_step(RvInstance *m, double h)
{
    double x0[RV_N_X], k1[RV_N_X], k2[RV_N_X], k3[RV_N_X], k4[RV_N_X], xs[RV_N_X];
    const double t0 = m->time;
    int i;
    rv_get_states(m, x0, MODEL_N_STATES);
    RAMP(m, 0.0);
    rv_get_derivatives(m, k1, MODEL_N_STATES);
    for (i = 0; i < MODEL_N_STATES; i++) xs[i] = x0[i] + 0.5 * h * k1[i];
    rv_set_time(m, t0 + 0.5 * h);
    rv_set_states(m, xs, MODEL_N_STATES);
    RAMP(m, 0.5);
    rv_get_derivatives(m, k2, MODEL_N_STATES);
    for (i = 0; i < MODEL_N_STATES; i++) xs[i] = x0[i] + 0.5 * h * k2[i];
    rv_set_states(m, xs, MODEL_N_STATES);
    rv_get_derivatives(m, k3, MODEL_N_STATES);
    for (i = 0; i < MODEL_N_STATES; i++) xs[i] = x0[i] + h * k3[i];
    rv_set_time(m, t0 + h);
    rv_set_states(m, xs, MODEL_N_STATES);
    RAMP(m, 1.0);
    rv_get_derivatives(m, k4, MODEL_N_STATES);
    for (i = 0; i < MODEL_N_STATES; i++)
        xs[i] = x0[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    rv_set_states(m, xs, MODEL_N_STATES);
}

RvStatus rv_do_step(RvInstance *m, double current_time, double step_size)
{
    const double end = current_time + step_size;
    int n_sub, k, i, changed;
    double h;
#if MODEL_N_SMOOTH_INPUTS > 0
    double u_new[RV_N_U];
    for (i = 0; i < MODEL_N_SMOOTH_INPUTS; i++) {
        u_new[i] = m->u_prev_valid ? m->u_next[i] : m->r[model_smooth_input_vr[i]];
        if (!m->u_prev_valid) m->u_prev[i] = u_new[i];
    }
    m->u_prev_valid = 1;
#endif
    if (step_size <= 0.0) {
        rv_log(m, RV_ERROR, "logStatusError", "communication step size %g s is not positive",
               step_size);
        return RV_ERROR;
    }
    n_sub = (int)ceil(step_size / MODEL_CS_MAX_STEP - 1e-9);
    if (n_sub < 1) n_sub = 1;
    h = step_size / n_sub;
    m->time = current_time;
    for (k = 0; k < n_sub; k++) {
#if MODEL_N_SMOOTH_INPUTS > 0
        smooth_inputs(m, u_new, (double)k / n_sub, (double)(k + 1) / n_sub, h);
#endif
        rk4_step(m, h);
        m->time = (k == n_sub - 1) ? end : current_time + (k + 1) * h;
        m->dirty = 1;
        evaluate(m);
#if MODEL_HAS_TIME_EVENTS
        {
            /* time events are handled at the end of the sub-step that reaches them */
            double t_event;
            if (rv_next_time_event(m, &t_event) && t_event <= m->time + 1e-12)
                rv_event_update(m, &changed);
        }
#endif
        if (m->terminate) {
            rv_log(m, RV_OK, "logEvents", "the model asks to end the simulation at t = %g s",
                   m->time);
            return RV_OK; /* the wrapper reports it; the step ends here */
        }
        for (i = 0; i < MODEL_N_STATES; i++) {
            if (!isfinite(m->r[model_state_vr[i]])) {
                rv_log(m, RV_ERROR, "logStatusError", "state %u is not finite at t = %g s",
                       model_state_vr[i], m->time);
                return RV_ERROR;
            }
        }
#if MODEL_N_EVENT_INDICATORS > 0
        {
            /* state events are handled at the end of the sub-step in which they occur */
            double z[RV_N_Z];
            int crossed = 0;
            model_event_indicators(m, z);
            for (i = 0; i < MODEL_N_EVENT_INDICATORS; i++)
                if ((m->z[i] > 0.0) != (z[i] > 0.0)) crossed = 1;
            if (crossed) rv_event_update(m, &changed);
            else memcpy(m->z, z, sizeof z);
        }
#else
        (void)changed;
#endif
    }
#if MODEL_N_SMOOTH_INPUTS > 0
    for (i = 0; i < MODEL_N_SMOOTH_INPUTS; i++) {
        m->u_prev[i] = u_new[i];
        m->u_next[i] = u_new[i];
        m->r[model_smooth_input_vr[i]] = u_new[i];
    }
#endif
    return RV_OK;
}

void *rv_get_state(RvInstance *m)
{
    RvInstance *copy = (RvInstance *)malloc(sizeof(RvInstance));
    if (copy) memcpy(copy, m, sizeof(RvInstance));
    return copy;
}

void rv_set_state(RvInstance *m, const void *state)
{
    const RvInstance *s = (const RvInstance *)state;
    m->time = s->time;
    memcpy(m->r, s->r, sizeof m->r);
    memcpy(m->z, s->z, sizeof m->z);
    m->mode = s->mode;
    m->dirty = 1;
}

size_t rv_state_size(void) { return sizeof(RvInstance); }
