/* railval's Windows bridge, server side: a Windows console program, run under Wine by
 * the client library, that loads one FMU's win64 DLL and makes the FMI 2.0 calls the
 * client sends over standard input, replying over standard output (see bridge.h).
 *
 * Usage: railval-bridge-server.exe DLL
 *
 * The DLL's own writes to standard output go to standard error (the protocol keeps the
 * original standard output to itself). The server ends when its input ends.
 */
#include <windows.h>
#include <fcntl.h>
#include <io.h>
#include <stdarg.h>
#include <stdio.h>

#include "bridge.h"
#include "fmi2FunctionTypes.h"

static HANDLE in_pipe, out_pipe;
static HMODULE dll;
static char load_error[1024];
static fmi2Component component;

static int read_all(void *data, DWORD n) {
    char *p = (char *)data;
    while (n) {
        DWORD got = 0;
        if (!ReadFile(in_pipe, p, n, &got, NULL) || got == 0) return 0;
        p += got;
        n -= got;
    }
    return 1;
}

static int write_all(const void *data, DWORD n) {
    const char *p = (const char *)data;
    while (n) {
        DWORD put = 0;
        if (!WriteFile(out_pipe, p, n, &put, NULL) || put == 0) return 0;
        p += put;
        n -= put;
    }
    return 1;
}

static void reply(uint32_t kind, int32_t status, const Buffer *body) {
    uint32_t header[2] = {kind, (uint32_t)(sizeof status + (body ? body->size : 0))};
    if (!write_all(header, sizeof header) || !write_all(&status, sizeof status) ||
        (body && body->size && !write_all(body->data, (DWORD)body->size)))
        ExitProcess(3); /* the client is gone */
}

static void log_text(int32_t status, const char *category, const char *text) {
    Buffer b = {0};
    buf_str(&b, category);
    buf_str(&b, text);
    reply(REPLY_LOG, status, &b);
    free(b.data);
}

/* the FMU's logger: the message formatted here and passed to the client */
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    (void)name;
    va_list args, again;
    va_start(args, message);
    va_copy(again, args);
    int n = vsnprintf(NULL, 0, message ? message : "", args);
    char *text = (char *)malloc(n > 0 ? (size_t)n + 1 : 1);
    if (text) {
        if (n > 0)
            vsnprintf(text, (size_t)n + 1, message, again);
        else
            text[0] = '\0';
        log_text(status, category, text);
        free(text);
    }
    va_end(again);
    va_end(args);
}

static void *function(const char *name) {
    void *f = dll ? (void *)GetProcAddress(dll, name) : NULL;
    if (!f) {
        char text[256];
        snprintf(text, sizeof text, "railval bridge: the FMU's DLL does not export %s", name);
        log_text(fmi2Error, "logStatusError", text);
    }
    return f;
}

/* look `name` up (an error without it) and call it, its status in `status` */
#define CALL(name, ...)                                                                   \
    do {                                                                                  \
        name##TYPE *f_ = (name##TYPE *)function(#name);                                   \
        if (!f_) return fmi2Error;                                                        \
        status = f_(__VA_ARGS__);                                                         \
    } while (0)

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

typedef struct { /* arguments read from a request, freed after the call */
    void *block[4];
    char **strings;
    size_t n_strings;
} Scratch;

static void *keep(Scratch *s, void *p) {
    for (int i = 0; i < 4; i++)
        if (!s->block[i]) return s->block[i] = p;
    return p; /* never more than four blocks */
}

static char **read_strings(Reader *r, Scratch *s, size_t n) {
    s->strings = (char **)calloc(n ? n : 1, sizeof(char *));
    if (!s->strings) {
        r->failed = 1;
        return NULL;
    }
    s->n_strings = n;
    for (size_t i = 0; i < n && !r->failed; i++) rd_str(r, &s->strings[i]);
    return s->strings;
}

static void free_scratch(Scratch *s) {
    for (int i = 0; i < 4; i++) free(s->block[i]);
    for (size_t i = 0; i < s->n_strings; i++) free(s->strings[i]);
    free(s->strings);
}

static fmi2Status values_call(uint32_t op, Reader *r, Buffer *out, Scratch *s) {
    fmi2Status status = fmi2OK;
    size_t n = rd_u32(r);
    fmi2ValueReference *vr = (fmi2ValueReference *)keep(s, rd_array(r, n, sizeof *vr));
    if (r->failed) return fmi2Fatal;
    switch (op) {
    case OP_GET_REAL: {
        fmi2Real *v = (fmi2Real *)keep(s, calloc(n ? n : 1, sizeof *v));
        CALL(fmi2GetReal, component, vr, n, v);
        buf_put(out, v, n * sizeof *v);
        break;
    }
    case OP_GET_INTEGER:
    case OP_GET_BOOLEAN: {
        fmi2Integer *v = (fmi2Integer *)keep(s, calloc(n ? n : 1, sizeof *v));
        if (op == OP_GET_INTEGER)
            CALL(fmi2GetInteger, component, vr, n, v);
        else
            CALL(fmi2GetBoolean, component, vr, n, (fmi2Boolean *)v);
        buf_put(out, v, n * sizeof *v);
        break;
    }
    case OP_GET_STRING: {
        fmi2String *v = (fmi2String *)keep(s, calloc(n ? n : 1, sizeof *v));
        CALL(fmi2GetString, component, vr, n, v);
        for (size_t i = 0; i < n; i++) buf_str(out, v[i]);
        break;
    }
    case OP_SET_REAL: {
        fmi2Real *v = (fmi2Real *)keep(s, rd_array(r, n, sizeof *v));
        if (r->failed) return fmi2Fatal;
        CALL(fmi2SetReal, component, vr, n, v);
        break;
    }
    case OP_SET_INTEGER:
    case OP_SET_BOOLEAN: {
        fmi2Integer *v = (fmi2Integer *)keep(s, rd_array(r, n, sizeof *v));
        if (r->failed) return fmi2Fatal;
        if (op == OP_SET_INTEGER)
            CALL(fmi2SetInteger, component, vr, n, v);
        else
            CALL(fmi2SetBoolean, component, vr, n, (const fmi2Boolean *)v);
        break;
    }
    case OP_SET_STRING: {
        char **v = read_strings(r, s, n);
        if (r->failed) return fmi2Fatal;
        CALL(fmi2SetString, component, vr, n, (const fmi2String *)v);
        break;
    }
    case OP_SET_REAL_INPUT_DERIVATIVES: {
        fmi2Integer *order = (fmi2Integer *)keep(s, rd_array(r, n, sizeof *order));
        fmi2Real *v = (fmi2Real *)keep(s, rd_array(r, n, sizeof *v));
        if (r->failed) return fmi2Fatal;
        CALL(fmi2SetRealInputDerivatives, component, vr, n, order, v);
        break;
    }
    case OP_GET_REAL_OUTPUT_DERIVATIVES: {
        fmi2Integer *order = (fmi2Integer *)keep(s, rd_array(r, n, sizeof *order));
        fmi2Real *v = (fmi2Real *)keep(s, calloc(n ? n : 1, sizeof *v));
        if (r->failed) return fmi2Fatal;
        CALL(fmi2GetRealOutputDerivatives, component, vr, n, order, v);
        buf_put(out, v, n * sizeof *v);
        break;
    }
    case OP_GET_DIRECTIONAL_DERIVATIVE: {
        size_t nk = rd_u32(r);
        fmi2ValueReference *known = (fmi2ValueReference *)keep(s, rd_array(r, nk, sizeof *known));
        fmi2Real *seed = (fmi2Real *)keep(s, rd_array(r, nk, sizeof *seed));
        fmi2Real *v = (fmi2Real *)keep(s, calloc(n ? n : 1, sizeof *v));
        if (r->failed) return fmi2Fatal;
        CALL(fmi2GetDirectionalDerivative, component, vr, n, known, nk, seed, v);
        buf_put(out, v, n * sizeof *v);
        break;
    }
    }
    return status;
}

static fmi2Status states_call(uint32_t op, Reader *r, Buffer *out, Scratch *s) {
    fmi2Status status = fmi2OK;
    size_t n = rd_u32(r);
    if (op == OP_SET_CONTINUOUS_STATES) {
        fmi2Real *x = (fmi2Real *)keep(s, rd_array(r, n, sizeof *x));
        if (r->failed) return fmi2Fatal;
        CALL(fmi2SetContinuousStates, component, x, n);
        return status;
    }
    fmi2Real *v = (fmi2Real *)keep(s, calloc(n ? n : 1, sizeof *v));
    if (r->failed || !v) return fmi2Fatal;
    if (op == OP_GET_DERIVATIVES)
        CALL(fmi2GetDerivatives, component, v, n);
    else if (op == OP_GET_EVENT_INDICATORS)
        CALL(fmi2GetEventIndicators, component, v, n);
    else if (op == OP_GET_CONTINUOUS_STATES)
        CALL(fmi2GetContinuousStates, component, v, n);
    else
        CALL(fmi2GetNominalsOfContinuousStates, component, v, n);
    buf_put(out, v, n * sizeof *v);
    return status;
}

static fmi2Status state_call(uint32_t op, Reader *r, Buffer *out, Scratch *s) {
    fmi2Status status = fmi2OK;
    fmi2FMUstate state = (fmi2FMUstate)(uintptr_t)rd_u64(r);
    if (op == OP_GET_FMU_STATE) {
        CALL(fmi2GetFMUstate, component, &state);
    } else if (op == OP_SET_FMU_STATE) {
        CALL(fmi2SetFMUstate, component, state);
    } else if (op == OP_FREE_FMU_STATE) {
        CALL(fmi2FreeFMUstate, component, &state);
    } else if (op == OP_SERIALIZED_FMU_STATE_SIZE) {
        size_t size = 0;
        CALL(fmi2SerializedFMUstateSize, component, state, &size);
        buf_u64(out, (uint64_t)size);
        return status;
    } else if (op == OP_SERIALIZE_FMU_STATE) {
        size_t size = (size_t)rd_u64(r);
        fmi2Byte *bytes = (fmi2Byte *)keep(s, calloc(size ? size : 1, 1));
        if (r->failed || !bytes) return fmi2Fatal;
        CALL(fmi2SerializeFMUstate, component, state, bytes, size);
        buf_put(out, bytes, size);
        return status;
    } else { /* OP_DESERIALIZE_FMU_STATE */
        size_t size = (size_t)rd_u64(r);
        fmi2Byte *bytes = (fmi2Byte *)keep(s, rd_array(r, size, 1));
        if (r->failed) return fmi2Fatal;
        CALL(fmi2DeSerializeFMUstate, component, bytes, size, &state);
    }
    buf_u64(out, (uint64_t)(uintptr_t)state);
    return status;
}

static fmi2Status instantiate(Reader *r, Scratch *s) {
    char *name, *guid, *resources;
    rd_str(r, &name);
    keep(s, name);
    int32_t type = rd_i32(r);
    rd_str(r, &guid);
    keep(s, guid);
    rd_str(r, &resources);
    keep(s, resources);
    int32_t visible = rd_i32(r), logging = rd_i32(r);
    if (r->failed) return fmi2Fatal;
    fmi2InstantiateTYPE *f = (fmi2InstantiateTYPE *)function("fmi2Instantiate");
    if (!f) return fmi2Error;
    component = f(name, (fmi2Type)type, guid, resources, &callbacks, visible, logging);
    return component ? fmi2OK : fmi2Error;
}

static fmi2Status dispatch(uint32_t op, Reader *r, Buffer *out, Scratch *s) {
    fmi2Status status = fmi2OK;
    switch (op) {
    case OP_HELLO:
        buf_u32(out, BRIDGE_PROTOCOL);
        buf_i32(out, dll != NULL);
        buf_str(out, load_error);
        return fmi2OK;
    case OP_INSTANTIATE:
        return instantiate(r, s);
    case OP_FREE_INSTANCE:
        if (component) {
            fmi2FreeInstanceTYPE *f = (fmi2FreeInstanceTYPE *)function("fmi2FreeInstance");
            if (f) f(component);
            component = NULL;
        }
        return fmi2OK;
    case OP_SET_DEBUG_LOGGING: {
        int32_t on = rd_i32(r);
        size_t n = rd_u32(r);
        char **categories = read_strings(r, s, n);
        if (r->failed) return fmi2Fatal;
        CALL(fmi2SetDebugLogging, component, on, n, (const fmi2String *)categories);
        return status;
    }
    case OP_SETUP_EXPERIMENT: {
        int32_t tol_defined = rd_i32(r);
        double tol = rd_f64(r), start = rd_f64(r);
        int32_t stop_defined = rd_i32(r);
        double stop = rd_f64(r);
        if (r->failed) return fmi2Fatal;
        CALL(fmi2SetupExperiment, component, tol_defined, tol, start, stop_defined, stop);
        return status;
    }
    case OP_ENTER_INITIALIZATION_MODE: CALL(fmi2EnterInitializationMode, component); return status;
    case OP_EXIT_INITIALIZATION_MODE: CALL(fmi2ExitInitializationMode, component); return status;
    case OP_TERMINATE: CALL(fmi2Terminate, component); return status;
    case OP_RESET: CALL(fmi2Reset, component); return status;
    case OP_ENTER_EVENT_MODE: CALL(fmi2EnterEventMode, component); return status;
    case OP_ENTER_CONTINUOUS_TIME_MODE: CALL(fmi2EnterContinuousTimeMode, component); return status;
    case OP_CANCEL_STEP: CALL(fmi2CancelStep, component); return status;
    case OP_GET_REAL: case OP_GET_INTEGER: case OP_GET_BOOLEAN: case OP_GET_STRING:
    case OP_SET_REAL: case OP_SET_INTEGER: case OP_SET_BOOLEAN: case OP_SET_STRING:
    case OP_SET_REAL_INPUT_DERIVATIVES: case OP_GET_REAL_OUTPUT_DERIVATIVES:
    case OP_GET_DIRECTIONAL_DERIVATIVE:
        return values_call(op, r, out, s);
    case OP_SET_CONTINUOUS_STATES: case OP_GET_DERIVATIVES: case OP_GET_EVENT_INDICATORS:
    case OP_GET_CONTINUOUS_STATES: case OP_GET_NOMINALS_OF_CONTINUOUS_STATES:
        return states_call(op, r, out, s);
    case OP_GET_FMU_STATE: case OP_SET_FMU_STATE: case OP_FREE_FMU_STATE:
    case OP_SERIALIZED_FMU_STATE_SIZE: case OP_SERIALIZE_FMU_STATE:
    case OP_DESERIALIZE_FMU_STATE:
        return state_call(op, r, out, s);
    case OP_NEW_DISCRETE_STATES: {
        fmi2EventInfo info;
        info.newDiscreteStatesNeeded = rd_i32(r);
        info.terminateSimulation = rd_i32(r);
        info.nominalsOfContinuousStatesChanged = rd_i32(r);
        info.valuesOfContinuousStatesChanged = rd_i32(r);
        info.nextEventTimeDefined = rd_i32(r);
        info.nextEventTime = rd_f64(r);
        if (r->failed) return fmi2Fatal;
        CALL(fmi2NewDiscreteStates, component, &info);
        buf_i32(out, info.newDiscreteStatesNeeded);
        buf_i32(out, info.terminateSimulation);
        buf_i32(out, info.nominalsOfContinuousStatesChanged);
        buf_i32(out, info.valuesOfContinuousStatesChanged);
        buf_i32(out, info.nextEventTimeDefined);
        buf_f64(out, info.nextEventTime);
        return status;
    }
    case OP_COMPLETED_INTEGRATOR_STEP: {
        int32_t no_prior = rd_i32(r);
        fmi2Boolean enter = fmi2False, terminate = fmi2False;
        if (r->failed) return fmi2Fatal;
        CALL(fmi2CompletedIntegratorStep, component, no_prior, &enter, &terminate);
        buf_i32(out, enter);
        buf_i32(out, terminate);
        return status;
    }
    case OP_SET_TIME: {
        double t = rd_f64(r);
        if (r->failed) return fmi2Fatal;
        CALL(fmi2SetTime, component, t);
        return status;
    }
    case OP_DO_STEP: {
        double t = rd_f64(r), h = rd_f64(r);
        int32_t no_prior = rd_i32(r);
        if (r->failed) return fmi2Fatal;
        CALL(fmi2DoStep, component, t, h, no_prior);
        return status;
    }
    case OP_GET_STATUS: case OP_GET_REAL_STATUS: case OP_GET_INTEGER_STATUS:
    case OP_GET_BOOLEAN_STATUS: case OP_GET_STRING_STATUS: {
        fmi2StatusKind kind = (fmi2StatusKind)rd_i32(r);
        if (r->failed) return fmi2Fatal;
        if (op == OP_GET_STATUS) {
            fmi2Status value = fmi2OK;
            CALL(fmi2GetStatus, component, kind, &value);
            buf_i32(out, value);
        } else if (op == OP_GET_REAL_STATUS) {
            fmi2Real value = 0;
            CALL(fmi2GetRealStatus, component, kind, &value);
            buf_f64(out, value);
        } else if (op == OP_GET_STRING_STATUS) {
            fmi2String value = NULL;
            CALL(fmi2GetStringStatus, component, kind, &value);
            buf_str(out, value);
        } else {
            fmi2Integer value = 0;
            if (op == OP_GET_INTEGER_STATUS)
                CALL(fmi2GetIntegerStatus, component, kind, &value);
            else
                CALL(fmi2GetBooleanStatus, component, kind, (fmi2Boolean *)&value);
            buf_i32(out, value);
        }
        return status;
    }
    }
    log_text(fmi2Fatal, "logStatusFatal", "railval bridge: unknown request");
    return fmi2Fatal;
}

static void load(const char *path) {
    char folder[MAX_PATH];
    snprintf(folder, sizeof folder, "%s", path);
    char *slash = strrchr(folder, '\\');
    if (slash) {
        *slash = '\0';
        SetDllDirectoryA(folder); /* the DLLs the FMU's DLL needs, beside it */
    }
    dll = LoadLibraryExA(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
    if (!dll) {
        DWORD code = GetLastError();
        char text[512] = "";
        FormatMessageA(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, NULL, code,
                       0, text, sizeof text, NULL);
        snprintf(load_error, sizeof load_error, "LoadLibrary(%s) failed: error %lu %s%s", path,
                 (unsigned long)code, text,
                 code == ERROR_MOD_NOT_FOUND ? " (the DLL or a DLL it imports is missing)" : "");
    }
}

int main(int argc, char **argv) {
    /* the protocol's pipes are kept as copies of the standard handles; then whatever the
     * DLL writes to standard output goes to standard error, and it reads nothing */
    HANDLE self = GetCurrentProcess();
    if (!DuplicateHandle(self, GetStdHandle(STD_INPUT_HANDLE), self, &in_pipe, 0, FALSE,
                         DUPLICATE_SAME_ACCESS) ||
        !DuplicateHandle(self, GetStdHandle(STD_OUTPUT_HANDLE), self, &out_pipe, 0, FALSE,
                         DUPLICATE_SAME_ACCESS)) {
        fprintf(stderr, "railval bridge: cannot keep the standard handles\n");
        return 3;
    }
    _dup2(2, 1);
    int nothing = _open("NUL", _O_RDONLY);
    if (nothing >= 0) _dup2(nothing, 0);
    SetStdHandle(STD_OUTPUT_HANDLE, GetStdHandle(STD_ERROR_HANDLE));
    SetStdHandle(STD_INPUT_HANDLE, (HANDLE)_get_osfhandle(0));
    if (argc != 2) {
        fprintf(stderr, "usage: railval-bridge-server.exe DLL\n");
        return 2;
    }
    load(argv[1]);
    for (;;) {
        uint32_t header[2];
        if (!read_all(header, sizeof header)) break; /* the client closed: done */
        unsigned char *payload = (unsigned char *)malloc(header[1] ? header[1] : 1);
        if (!payload || (header[1] && !read_all(payload, header[1]))) break;
        Reader r = {payload, header[1], 0, 0};
        Buffer out = {0};
        Scratch s = {{0}, NULL, 0};
        fmi2Status status = dispatch(header[0], &r, &out, &s);
        if (out.failed) {
            log_text(fmi2Fatal, "logStatusFatal", "railval bridge: out of memory");
            status = fmi2Fatal;
            out.size = 0;
        }
        reply(REPLY_RESULT, status, &out);
        free(out.data);
        free_scratch(&s);
        free(payload);
    }
    if (component) {
        fmi2FreeInstanceTYPE *f = (fmi2FreeInstanceTYPE *)function("fmi2FreeInstance");
        if (f) f(component);
    }
    return 0;
}
