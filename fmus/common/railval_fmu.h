/*
 * railval_fmu.h - the interface between a model's equations and railval's FMI 2.0 / 3.0
 * wrappers (fmi2_wrapper.c, fmi3_wrapper.c) and their shared core (railval_core.c).
 *
 * A model provides model.h, which defines
 *   MODEL_IDENTIFIER_STRING   model identifier, for log messages
 *   MODEL_GUID                GUID (FMI 2) / instantiation token (FMI 3), checked at instantiation
 *   MODEL_N_REALS             number of Real/Float64 variables; value references 0 .. N-1
 *   MODEL_N_STATES            number of continuous states
 *   MODEL_N_EVENT_INDICATORS  number of event indicators (may be 0)
 *   MODEL_VR_TIME             value reference of the independent variable time, or -1
 *   MODEL_CS_MAX_STEP         largest internal step of the Co-Simulation integrator [s]
 * and model.c, which implements the functions declared at the end of this file.
 *
 * All Real/Float64 variables live in one array r[] indexed by value reference; the
 * continuous states and their derivatives are variables too (model_state_vr[],
 * model_derivative_vr[]).
 */
#ifndef RAILVAL_FMU_H
#define RAILVAL_FMU_H

#include <stddef.h>
#include "model.h"

#if MODEL_N_EVENT_INDICATORS > 0
#define RV_N_Z MODEL_N_EVENT_INDICATORS
#else
#define RV_N_Z 1
#endif

#if MODEL_N_STATES > 0
#define RV_N_X MODEL_N_STATES
#else
#define RV_N_X 1
#endif

/* Optional: MODEL_N_SMOOTH_INPUTS > 0 with model_smooth_input_vr[] makes Co-Simulation
   ramp those inputs linearly from their value at the previous communication point to the
   value set for this step (a first-order hold delayed by one step) instead of holding
   them: a stiff model (a wheel on a track spring) would otherwise ring at every step.
   A value set between steps is kept for the next step and not seen by the outputs before
   it, so that outputs and states agree on the (delayed) input. */
#ifndef MODEL_N_SMOOTH_INPUTS
#define MODEL_N_SMOOTH_INPUTS 0
#endif
#if MODEL_N_SMOOTH_INPUTS > 0
#define RV_N_U MODEL_N_SMOOTH_INPUTS
#else
#define RV_N_U 1
#endif

typedef enum { RV_OK = 0, RV_WARNING = 1, RV_DISCARD = 2, RV_ERROR = 3, RV_FATAL = 4 } RvStatus;

typedef enum {
    RV_INSTANTIATED, RV_INITIALIZATION, RV_EVENT, RV_CONTINUOUS, RV_STEP, RV_TERMINATED
} RvMode;

/* logger supplied by the wrapper: (instance, status, category, message) */
struct RvInstance;
typedef void (*RvLogger)(struct RvInstance *inst, RvStatus status, const char *category,
                         const char *message);

typedef struct RvInstance {
    /* model data: read and written by model.c */
    double time;                     /* [s] */
    double r[MODEL_N_REALS];         /* every Real/Float64 variable, by value reference */
    void *user;                      /* model-specific data, owned by model.c */
    int terminate;                   /* set to 1 by model.c to ask the importer to end the
                                        simulation (reported as terminateSimulation; FMI 2
                                        Co-Simulation: fmi2DoStep returns fmi2Discard) */

    /* wrapper data */
    RvMode mode;
    int is_cosimulation;
    int dirty;                       /* derivatives and outputs need re-evaluation */
    int logging_on;
    double z[RV_N_Z];                /* event indicators at the last accepted point */
    double u_prev[RV_N_U];           /* smoothed inputs at the previous communication point */
    int u_prev_valid;
    double u_next[RV_N_U];           /* smoothed inputs set between steps, for the next step:
                                        the model (and so its outputs) sees them one step
                                        later, the delay the ramp implies */
    double ramp_a[RV_N_U], ramp_b[RV_N_U]; /* smoothed inputs at a sub-step's start and end */
    int ramp_on;
    char instance_name[128];
    RvLogger logger;
    void *environment;               /* the wrapper's own data (callbacks) */
} RvInstance;

/* ---- provided by model.c ---- */
#if MODEL_N_SMOOTH_INPUTS > 0
extern const unsigned int model_smooth_input_vr[RV_N_U];
#endif
extern const unsigned int model_state_vr[RV_N_X];
extern const unsigned int model_derivative_vr[RV_N_X];
/* set every variable to its start value (called at instantiation and reset) */
void model_set_start_values(RvInstance *m);
/* called on leaving initialization mode; return 0 on success */
int model_initialize(RvInstance *m);
/* compute derivatives and outputs from time, states, inputs and parameters */
void model_evaluate(RvInstance *m);
/* event indicators (only called when MODEL_N_EVENT_INDICATORS > 0) */
void model_event_indicators(RvInstance *m, double *z);
/* handle an event; return 1 when the continuous states changed */
int model_event_update(RvInstance *m);
/* Optional: with MODEL_HAS_TIME_EVENTS 1, the time of the next time event after the
   current time, or a negative value when there is none. */
#ifndef MODEL_HAS_TIME_EVENTS
#define MODEL_HAS_TIME_EVENTS 0
#endif
#if MODEL_HAS_TIME_EVENTS
double model_next_time_event(RvInstance *m);
#endif
/* release m->user */
void model_free(RvInstance *m);

/* ---- provided by railval_core.c, used by the wrappers ---- */
RvInstance *rv_instantiate(const char *name, const char *token, int is_cosimulation,
                           int logging_on, RvLogger logger, void *environment);
void rv_free(RvInstance *m);
void rv_reset(RvInstance *m);
void rv_log(RvInstance *m, RvStatus status, const char *category, const char *fmt, ...);
RvStatus rv_exit_initialization(RvInstance *m);
RvStatus rv_get_real(RvInstance *m, const unsigned int vr[], size_t n, double value[]);
RvStatus rv_set_real(RvInstance *m, const unsigned int vr[], size_t n, const double value[]);
RvStatus rv_set_time(RvInstance *m, double time);
RvStatus rv_set_states(RvInstance *m, const double x[], size_t n);
RvStatus rv_get_states(RvInstance *m, double x[], size_t n);
RvStatus rv_get_derivatives(RvInstance *m, double dx[], size_t n);
RvStatus rv_get_event_indicators(RvInstance *m, double z[], size_t n);
RvStatus rv_get_nominals(RvInstance *m, double nominals[], size_t n);
/* event iteration: sets *states_changed; returns status */
RvStatus rv_event_update(RvInstance *m, int *states_changed);
/* next time event after the current time; returns 0 when there is none */
int rv_next_time_event(RvInstance *m, double *time);
RvStatus rv_do_step(RvInstance *m, double current_time, double step_size);
/* FMU state: an opaque copy of the instance */
void *rv_get_state(RvInstance *m);
void rv_set_state(RvInstance *m, const void *state);
size_t rv_state_size(void);

#endif
