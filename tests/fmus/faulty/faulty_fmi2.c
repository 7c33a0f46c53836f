/*
 * faulty_fmi2.c - a deliberately faulty FMI 2.0 Co-Simulation FMU for railval's fault
 * isolation tests: it fails, by the value of its parameter "fault", the ways a vendor
 * FMU can fail inside one section (from t = 0.5 s on):
 *
 *   fault 0  healthy: y_k = 1000 * curvature at wheelset k + speed
 *   fault 1  segmentation fault (the process dies by SIGSEGV)
 *   fault 2  an endless loop in fmi2DoStep (the section hangs)
 *   fault 3  fmi2DoStep returns fmi2Error, with a log message
 *   fault 4  y1 becomes NaN
 *   fault 5  exit(0) inside fmi2DoStep (the process ends "successfully")
 *   fault 6  exit(3) inside fmi2DoStep
 *   fault 7  abort() (SIGABRT)
 *   fault 8  1 MB per step to stdout and to stderr (a model that floods the terminal)
 *   fault 9  starts a child process (once; not in a win64 build) that sleeps 10 minutes, writes its pid to
 *            stdout ("child pid N") and goes on healthy
 *   fault 10 healthy, but logs a warning through the FMI logger at every step
 *   fault 11 healthy, but slow: every step sleeps 2 ms (a section takes seconds of wall
 *            time without loading the machine)
 *
 * Variables (value references):
 *   Real 0 speed                parameter [m/s]
 *   Real 1 fault                parameter (0 .. 11, as above)
 *   Real 2 track.ws1.curvature  input [1/m]
 *   Real 3 track.ws2.curvature  input [1/m]
 *   Real 4 y1                   output [N]
 *   Real 5 y2                   output [N]
 */
#define _DEFAULT_SOURCE /* fork, sleep, usleep (faults 9, 11) */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define GUID "{b0c1f7e2-3a5d-4e69-8f12-6d7c9e0a4b33}"
#define NV 6

typedef struct {
    double v[NV];
    double t;
    fmi2CallbackFunctions cb;
    char name[64];
    int forked;
} F;

#define Fc ((F *)c)

static void outputs(F *f)
{
    f->v[4] = 1000.0 * f->v[2] + f->v[0];
    f->v[5] = 1000.0 * f->v[3] + f->v[0];
    if ((int)f->v[1] == 4 && f->t >= 0.5 - 1e-9) f->v[4] = NAN;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging)
{
    F *f;
    (void)location; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || strcmp(guid, GUID) != 0) return NULL;
    f = (F *)calloc(1, sizeof(F));
    if (!f) return NULL;
    if (cb) f->cb = *cb;
    strncpy(f->name, name ? name : "faulty", sizeof f->name - 1);
    f->v[0] = 10.0;
    return f;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                               fmi2Real t0, fmi2Boolean stop_defined, fmi2Real stop)
{
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    Fc->t = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { outputs(Fc); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c)
{
    double fault = Fc->v[1];
    memset(Fc->v, 0, sizeof Fc->v);
    Fc->v[0] = 10.0;
    Fc->v[1] = fault;
    Fc->t = 0.0;
    Fc->forked = 0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= NV) return fmi2Error;
        v[i] = Fc->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] > 3) return fmi2Error;
        Fc->v[vr[i]] = v[i];
    }
    outputs(Fc);
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    (void)c; (void)vr; (void)v;
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    (void)c; (void)vr; (void)v;
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    (void)c; (void)vr; (void)v;
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    (void)c; (void)vr; (void)v;
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    (void)c; (void)vr; (void)v;
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    (void)c; (void)vr; (void)v;
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    int fault = (int)Fc->v[1];
    (void)no_set_prior;
    if (h <= 0.0) return fmi2Error;
    Fc->t = t + h;
    if (Fc->t >= 0.5 - 1e-9) {
        if (fault == 1) raise(SIGSEGV);
        if (fault == 2) {
            volatile unsigned long spin = 0;
            for (;;) spin++;
        }
        if (fault == 3) {
            if (Fc->cb.logger)
                Fc->cb.logger(Fc->cb.componentEnvironment, Fc->name, fmi2Error, "error",
                              "fault 3: the model diverged at t = %g s", Fc->t);
            return fmi2Error;
        }
        if (fault == 5) exit(0);
        if (fault == 6) exit(3);
        if (fault == 7) abort();
        if (fault == 8) {
            static char block[1 << 20];
            memset(block, 'x', sizeof block - 1);
            block[sizeof block - 1] = '\n';
            fwrite(block, 1, sizeof block, stdout);
            fwrite(block, 1, sizeof block, stderr);
        }
#ifndef _WIN32 /* a win64 build (the Wine bridge's test) has no fork: fault 9 is healthy */
        if (fault == 9 && !Fc->forked) {
            pid_t child = fork();
            if (child == 0) {
                sleep(600);
                _exit(0);
            }
            Fc->forked = 1;
            printf("child pid %ld\n", (long)child);
            fflush(stdout);
        }
#endif
    }
    if (fault == 11) usleep(2000);
    if (fault == 10 && Fc->cb.logger)
        Fc->cb.logger(Fc->cb.componentEnvironment, Fc->name, fmi2Warning, "warning",
                      "fault 10: the wheel-rail contact left its table at t = %g s", Fc->t);
    outputs(Fc);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
{
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{
    (void)s;
    *v = Fc->t;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{
    (void)c; (void)s;
    *v = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}
