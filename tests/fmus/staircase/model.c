/* Event test model: see model.h. */
#include <math.h>
#include "railval_fmu.h"

const unsigned int model_state_vr[RV_N_X] = {VR_X, VR_W};
const unsigned int model_derivative_vr[RV_N_X] = {VR_DER_X, VR_DER_W};

void model_set_start_values(RvInstance *m)
{
    m->r[VR_X] = 0.0;
    m->r[VR_N] = 0.0;
    m->r[VR_M] = 0.0;
    m->r[VR_PERIOD] = 1.0;
    m->r[VR_LEVEL0] = 0.6;
    m->r[VR_U] = 0.0;
    m->r[VR_W] = 0.0;
    m->r[VR_U_SEEN] = 0.0;
}

int model_initialize(RvInstance *m) { m->r[VR_U_SEEN] = m->r[VR_U]; return 0; }

void model_evaluate(RvInstance *m)
{
    m->r[VR_DER_X] = 1.0;
    m->r[VR_DER_W] = m->r[VR_U];
    m->r[VR_U_SEEN] = m->r[VR_U];
}

void model_event_indicators(RvInstance *m, double *z)
{
    z[0] = m->r[VR_X] - (m->r[VR_LEVEL0] + m->r[VR_M]);
}

int model_event_update(RvInstance *m)
{
    double period = m->r[VR_PERIOD];
    while (m->time >= (m->r[VR_N] + 1.0) * period - 1e-9) m->r[VR_N] += 1.0;
    while (m->r[VR_X] >= m->r[VR_LEVEL0] + m->r[VR_M] - 1e-9) m->r[VR_M] += 1.0;
    m->r[VR_U_SEEN] = m->r[VR_U];
    return 0;
}

double model_next_time_event(RvInstance *m) { return (m->r[VR_N] + 1.0) * m->r[VR_PERIOD]; }

void model_free(RvInstance *m) { (void)m; }
