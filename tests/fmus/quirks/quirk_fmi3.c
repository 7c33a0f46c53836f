/*
 * quirk_fmi3.c - a small hand-written FMI 3.0 Co-Simulation FMU with an array output,
 * for railval's compatibility tests (exports only what FMI 3 Co-Simulation needs).
 *
 *   Float64 0 time       independent
 *   Float64 1 u          input
 *   Float64 2 y[3]       output array, y[i] = (i + 1) t + u   (i = 0, 1, 2)
 *   Float64 3 total      output, y[0] + y[1] + y[2]
 *   Int32   4 count      output, floor(10 t)
 *   Float32 5 half       output, t / 2
 *   Boolean 6 late       output, t >= 0.5
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define TOKEN "{c0a3f1e2-4b5d-4e6f-8a7b-9c0d1e2f3a4b}"

typedef struct {
    double t, u;
} A;

#define Ac ((A *)instance)

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3Boolean event_mode, fmi3Boolean early_return,
    const fmi3ValueReference required[], size_t n_required, fmi3InstanceEnvironment env,
    fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update)
{
    A *a;
    (void)name; (void)resources; (void)visible; (void)logging; (void)event_mode;
    (void)early_return; (void)required; (void)n_required; (void)env; (void)log; (void)update;
    if (strcmp(token, TOKEN) != 0) return NULL;
    a = (A *)calloc(1, sizeof(A));
    return a;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tol_defined,
                                       fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean stop_defined, fmi3Float64 stop)
{
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    Ac->t = t0;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance instance) { (void)instance; return fmi3OK; }

fmi3Status fmi3Reset(fmi3Instance instance)
{
    Ac->t = 0.0;
    Ac->u = 0.0;
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t n_values)
{
    size_t i, k = 0;
    int j;
    for (i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case 0: if (k >= n_values) return fmi3Error; values[k++] = Ac->t; break;
        case 1: if (k >= n_values) return fmi3Error; values[k++] = Ac->u; break;
        case 2:
            if (k + 3 > n_values) return fmi3Error;
            for (j = 0; j < 3; j++) values[k++] = (j + 1) * Ac->t + Ac->u;
            break;
        case 3: if (k >= n_values) return fmi3Error; values[k++] = 6.0 * Ac->t + 3.0 * Ac->u; break;
        default: return fmi3Error;
        }
    }
    return k == n_values ? fmi3OK : fmi3Error;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t n_values)
{
    if (nvr != n_values) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 1) return fmi3Error;
        Ac->u = values[i];
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean no_set_prior, fmi3Boolean *event_needed,
                      fmi3Boolean *terminate, fmi3Boolean *early_return,
                      fmi3Float64 *last_successful_time)
{
    (void)no_set_prior;
    Ac->t = t + h;
    *event_needed = fmi3False;
    *terminate = fmi3False;
    *early_return = fmi3False;
    *last_successful_time = Ac->t;
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t n_values)
{
    if (nvr != n_values) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 4) return fmi3Error;
        values[i] = (fmi3Int32)floor(10.0 * Ac->t + 1e-9);
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 values[], size_t n_values)
{
    (void)instance; (void)vr; (void)values; (void)n_values;
    return nvr ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetFloat32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float32 values[], size_t n_values)
{
    if (nvr != n_values) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 5) return fmi3Error;
        values[i] = (fmi3Float32)(0.5 * Ac->t);
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float32 values[], size_t n_values)
{
    (void)instance; (void)vr; (void)values; (void)n_values;
    return nvr ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t n_values)
{
    if (nvr != n_values) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 6) return fmi3Error;
        values[i] = Ac->t >= 0.5 - 1e-9;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t n_values)
{
    (void)instance; (void)vr; (void)values; (void)n_values;
    return nvr ? fmi3Error : fmi3OK;
}
