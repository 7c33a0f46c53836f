/*
 * quirk_fmi1.c - a small hand-written FMI 1.0 Co-Simulation (stand-alone) FMU, for
 * railval's compatibility tests. FMI 1.0 functions carry the model identifier as prefix.
 *
 *   Real 0 u   input
 *   Real 1 x   output, x' = 1 + u integrated exactly over each step (u held)
 *   Real 2 y   output, y = 2 u (direct feedthrough)
 */
#include <stdlib.h>
#include <string.h>

#include "fmi1Functions.h"

#define ID(name) QuirkFmi1_##name
#define GUID "{9b1d2c3e-4f5a-4b6c-8d7e-0f1a2b3c4d5e}"

typedef struct {
    double t, u, x;
} S;

#define Sc ((S *)c)

const char *ID(fmiGetTypesPlatform)(void) { return "standard32"; }
const char *ID(fmiGetVersion)(void) { return "1.0"; }

fmi1Component ID(fmiInstantiateSlave)(fmi1String name, fmi1String guid, fmi1String location,
                                      fmi1String mime, fmi1Real timeout, fmi1Boolean visible,
                                      fmi1Boolean interactive, fmi1CallbackFunctions functions,
                                      fmi1Boolean logging)
{
    (void)name; (void)location; (void)mime; (void)timeout; (void)visible; (void)interactive;
    (void)functions; (void)logging;
    if (strcmp(guid, GUID) != 0) return NULL;
    return calloc(1, sizeof(S));
}

fmi1Status ID(fmiInitializeSlave)(fmi1Component c, fmi1Real t0, fmi1Boolean stop_defined,
                                  fmi1Real stop)
{
    (void)stop_defined; (void)stop;
    Sc->t = t0;
    Sc->x = 0.0;
    return fmi1OK;
}

fmi1Status ID(fmiTerminateSlave)(fmi1Component c) { (void)c; return fmi1OK; }

fmi1Status ID(fmiResetSlave)(fmi1Component c)
{
    Sc->t = Sc->u = Sc->x = 0.0;
    return fmi1OK;
}

void ID(fmiFreeSlaveInstance)(fmi1Component c) { free(c); }

fmi1Status ID(fmiSetDebugLogging)(fmi1Component c, fmi1Boolean on)
{
    (void)c; (void)on;
    return fmi1OK;
}

fmi1Status ID(fmiSetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t n,
                          const fmi1Real v[])
{
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return fmi1Error;
        Sc->u = v[i];
    }
    return fmi1OK;
}

fmi1Status ID(fmiGetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t n,
                          fmi1Real v[])
{
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = Sc->u; break;
        case 1: v[i] = Sc->x; break;
        case 2: v[i] = 2.0 * Sc->u; break;
        default: return fmi1Error;
        }
    }
    return fmi1OK;
}

#define NO_VALUES(kind, type, qualifier)                                                  \
    fmi1Status ID(kind)(fmi1Component c, const fmi1ValueReference vr[], size_t n,       \
                        qualifier type v[])                                             \
    {                                                                                   \
        (void)c; (void)vr; (void)v;                                                     \
        return n ? fmi1Error : fmi1OK;                                                  \
    }
NO_VALUES(fmiSetInteger, fmi1Integer, const)
NO_VALUES(fmiSetBoolean, fmi1Boolean, const)
NO_VALUES(fmiSetString, fmi1String, const)
NO_VALUES(fmiGetInteger, fmi1Integer, )
NO_VALUES(fmiGetBoolean, fmi1Boolean, )
NO_VALUES(fmiGetString, fmi1String, )

fmi1Status ID(fmiSetRealInputDerivatives)(fmi1Component c, const fmi1ValueReference vr[],
                                          size_t n, const fmi1Integer order[],
                                          const fmi1Real v[])
{
    (void)c; (void)vr; (void)n; (void)order; (void)v;
    return fmi1Error;
}

fmi1Status ID(fmiGetRealOutputDerivatives)(fmi1Component c, const fmi1ValueReference vr[],
                                           size_t n, const fmi1Integer order[], fmi1Real v[])
{
    (void)c; (void)vr; (void)n; (void)order; (void)v;
    return fmi1Error;
}

fmi1Status ID(fmiCancelStep)(fmi1Component c) { (void)c; return fmi1Error; }

fmi1Status ID(fmiDoStep)(fmi1Component c, fmi1Real t, fmi1Real h, fmi1Boolean new_step)
{
    (void)new_step;
    Sc->x += (1.0 + Sc->u) * h;
    Sc->t = t + h;
    return fmi1OK;
}

fmi1Status ID(fmiGetStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Status *v)
{
    (void)c; (void)s; (void)v;
    return fmi1Discard;
}

fmi1Status ID(fmiGetRealStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Real *v)
{
    (void)s;
    *v = Sc->t;
    return fmi1OK;
}

fmi1Status ID(fmiGetIntegerStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Integer *v)
{
    (void)c; (void)s; (void)v;
    return fmi1Discard;
}

fmi1Status ID(fmiGetBooleanStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Boolean *v)
{
    (void)c; (void)s; (void)v;
    return fmi1Discard;
}

fmi1Status ID(fmiGetStringStatus)(fmi1Component c, const fmi1StatusKind s, fmi1String *v)
{
    (void)c; (void)s; (void)v;
    return fmi1Discard;
}
