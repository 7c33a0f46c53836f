/* railval's Windows bridge, client side: a Linux FMI 2.0 library that railval loads in
 * place of a Windows FMU's missing Linux binary. Each fmi2Instantiate starts its own
 * server (railval-bridge-server.exe under Wine) with two pipes as its standard input and
 * output, and every FMI call is passed to it (see bridge.h); the FMU's log messages come
 * back to the caller's logger. A server that dies (the DLL crashed) makes every later
 * call fmi2Fatal with a log message; the caller's process is not touched.
 *
 * The library reads its settings when it is loaded, from the file beside it named as
 * itself plus ".bridge", written by railval: lines "wine=PATH", "server=PATH", "dll=PATH"
 * (Unix paths), and "env=NAME=VALUE" for the server's environment. railval removes both
 * files once the library is loaded.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "bridge.h"
#include "fmi2Functions.h"

extern char **environ;

typedef struct {
    pid_t pid;
    int to, from; /* pipes to the server's input, from its output */
    int dead;
    fmi2CallbackFunctions callbacks;
    char *name;
    unsigned char *reply; /* the last result's payload */
    char **strings;       /* strings returned by the last fmi2GetString */
    size_t n_strings;
    Buffer pending;       /* requests not sent yet (deferred set calls) */
    uint32_t *ops;        /* their operations */
    size_t n_ops, ops_capacity;
} Bridge;

static void say(const fmi2CallbackFunctions *cb, const char *name, fmi2Status status,
                const char *category, const char *message) {
    if (cb && cb->logger)
        cb->logger(cb->componentEnvironment, name ? name : "", status, category ? category : "",
                   "%s", message);
}

static void sayf(Bridge *b, fmi2Status status, const char *format, ...) {
    char text[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    say(&b->callbacks, b->name, status, status >= fmi2Error ? "logStatusError" : "logAll", text);
}

static int write_all(int fd, const void *data, size_t n) {
    const char *p = (const char *)data;
    while (n) {
        ssize_t put = write(fd, p, n);
        if (put < 0 && errno == EINTR) continue;
        if (put <= 0) return 0;
        p += put;
        n -= (size_t)put;
    }
    return 1;
}

static int read_all(int fd, void *data, size_t n) {
    char *p = (char *)data;
    while (n) {
        ssize_t got = read(fd, p, n);
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0) return 0;
        p += got;
        n -= (size_t)got;
    }
    return 1;
}

static void server_gone(Bridge *b) {
    int status = 0;
    char why[256] = "it closed its output";
    pid_t ended = 0;
    for (int i = 0; i < 200 && b->pid > 0 && ended == 0; i++) { /* up to 2 s to end */
        ended = waitpid(b->pid, &status, WNOHANG);
        if (ended == 0) {
            struct timespec pause = {0, 10000000};
            nanosleep(&pause, NULL);
        }
    }
    if (ended == b->pid) {
        b->pid = -1;
        if (WIFEXITED(status) && WEXITSTATUS(status) == 0)
            snprintf(why, sizeof why,
                     "it ended with exit status 0: an exit() call inside the FMU, which FMI "
                     "does not allow");
        else if (WIFEXITED(status))
            snprintf(why, sizeof why,
                     "it ended with exit status %d: the DLL crashed, aborted (status 3) or "
                     "called exit()",
                     WEXITSTATUS(status));
        else if (WIFSIGNALED(status))
            snprintf(why, sizeof why, "it was killed by signal %d", WTERMSIG(status));
    }
    b->dead = 1;
    sayf(b, fmi2Fatal,
         "railval bridge: the FMU's Windows process under Wine stopped answering (%s; Wine's "
         "own messages, if any, are on standard error)",
         why);
}

/* A set call (fmi2SetTime, fmi2SetContinuousStates, fmi2SetReal/Integer/Boolean) is not
 * sent on its own: it returns fmi2OK at once and travels with the next other call, in the
 * same write (Model Exchange sets time, inputs and states before every derivative
 * evaluation: one round trip instead of four). The server runs the requests in order and
 * replies to each; a deferred call that fails is named in a log message and its status
 * is returned by the call it travelled with. Deferred requests stay under PENDING_MAX
 * bytes, so that a write never waits for the server (a pipe holds 64 KiB). */
#define PENDING_MAX 32768

static const char *op_name(uint32_t op) {
    switch (op) {
    case OP_SET_TIME: return "fmi2SetTime";
    case OP_SET_CONTINUOUS_STATES: return "fmi2SetContinuousStates";
    case OP_SET_REAL: return "fmi2SetReal";
    case OP_SET_INTEGER: return "fmi2SetInteger";
    case OP_SET_BOOLEAN: return "fmi2SetBoolean";
    default: return "an FMI function";
    }
}

static void append(Bridge *b, uint32_t op, const Buffer *args) {
    uint32_t header[2] = {op, (uint32_t)(args ? args->size : 0)};
    buf_put(&b->pending, header, sizeof header);
    if (header[1]) buf_put(&b->pending, args->data, header[1]);
    if (b->n_ops == b->ops_capacity) {
        size_t capacity = b->ops_capacity ? 2 * b->ops_capacity : 16;
        uint32_t *grown = (uint32_t *)realloc(b->ops, capacity * sizeof *grown);
        if (!grown) {
            b->pending.failed = 1;
            return;
        }
        b->ops = grown;
        b->ops_capacity = capacity;
    }
    b->ops[b->n_ops++] = op;
}

/* write the pending requests, read their results (log messages on the way go to the
 * logger); the worst status, the last result's payload in *result */
static fmi2Status exchange(Bridge *b, Reader *result) {
    size_t n = b->n_ops;
    int failed = b->pending.failed;
    int written = !failed && write_all(b->to, b->pending.data, b->pending.size);
    b->pending.size = 0;
    b->pending.failed = 0;
    b->n_ops = 0;
    if (failed) {
        sayf(b, fmi2Fatal, "railval bridge: out of memory");
        return fmi2Fatal;
    }
    if (!written) {
        server_gone(b);
        return fmi2Fatal;
    }
    fmi2Status worst = fmi2OK;
    for (size_t i = 0; i < n; i++) {
        for (;;) {
            uint32_t reply[2];
            int32_t status;
            if (!read_all(b->from, reply, sizeof reply) || reply[1] < sizeof status) {
                server_gone(b);
                return fmi2Fatal;
            }
            free(b->reply);
            b->reply = (unsigned char *)malloc(reply[1]);
            if (!b->reply || !read_all(b->from, b->reply, reply[1])) {
                server_gone(b);
                return fmi2Fatal;
            }
            memcpy(&status, b->reply, sizeof status);
            Reader r = {b->reply + sizeof status, reply[1] - sizeof status, 0, 0};
            if (reply[0] == REPLY_LOG) {
                char *category, *message;
                rd_str(&r, &category);
                rd_str(&r, &message);
                say(&b->callbacks, b->name, (fmi2Status)status, category,
                    message ? message : "(unreadable message)");
                free(category);
                free(message);
                continue;
            }
            if (i + 1 < n && status > fmi2Warning)
                sayf(b, (fmi2Status)status,
                     "railval bridge: %s (sent with the call after it) returned status %d",
                     op_name(b->ops[i]), (int)status);
            if (status > (int32_t)worst) worst = (fmi2Status)status;
            if (i + 1 == n && result) *result = r;
            break;
        }
    }
    return worst;
}

/* send one request (after the deferred ones) and wait for its result */
static fmi2Status call(Bridge *b, uint32_t op, const Buffer *args, Reader *result) {
    if (b->dead) return fmi2Fatal;
    if (args && args->failed) {
        sayf(b, fmi2Fatal, "railval bridge: out of memory");
        return fmi2Fatal;
    }
    append(b, op, args);
    return exchange(b, result);
}

/* a set call, sent with the next call (or now, when the deferred requests are many) */
static fmi2Status defer(Bridge *b, uint32_t op, const Buffer *args) {
    if (b->dead) return fmi2Fatal;
    if (args && args->failed) {
        sayf(b, fmi2Fatal, "railval bridge: out of memory");
        return fmi2Fatal;
    }
    append(b, op, args);
    return b->pending.size > PENDING_MAX ? exchange(b, NULL) : fmi2OK;
}

static fmi2Status simple(fmi2Component c, uint32_t op) { return call((Bridge *)c, op, NULL, NULL); }

/* call `op` with `args` (freed here); `bytes` of its result copied to `out` */
static fmi2Status call_into(fmi2Component c, uint32_t op, Buffer *args, void *out, size_t bytes) {
    Reader r = {0};
    fmi2Status status = call((Bridge *)c, op, args, &r);
    free(args->data);
    if (out && status <= fmi2Warning) {
        const void *p = rd_take(&r, bytes);
        if (!p) return fmi2Fatal;
        memcpy(out, p, bytes);
    }
    return status;
}

/* a set call with `args` (freed here), deferred */
static fmi2Status defer_free(fmi2Component c, uint32_t op, Buffer *args) {
    fmi2Status status = defer((Bridge *)c, op, args);
    free(args->data);
    return status;
}

/* settings ----------------------------------------------------------------------------- */

typedef struct {
    char *wine, *server, *dll;
    char **env;
    size_t n_env;
} Settings;

static void free_settings(Settings *s) {
    free(s->wine);
    free(s->server);
    free(s->dll);
    for (size_t i = 0; i < s->n_env; i++) free(s->env[i]);
    free(s->env);
}

static int read_settings(Settings *s, char *problem, size_t size) {
    Dl_info info;
    memset(s, 0, sizeof *s);
    if (!dladdr((void *)&fmi2Instantiate, &info) || !info.dli_fname) {
        snprintf(problem, size, "cannot find the bridge library's own path");
        return 0;
    }
    char path[4096];
    snprintf(path, sizeof path, "%s.bridge", info.dli_fname);
    FILE *f = fopen(path, "r");
    if (!f) {
        snprintf(problem, size, "cannot read %s: %s", path, strerror(errno));
        return 0;
    }
    char line[8192];
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = '\0';
        char *eq = strchr(line, '=');
        if (!eq) continue;
        *eq = '\0';
        char *value = strdup(eq + 1);
        if (!strcmp(line, "wine")) free(s->wine), s->wine = value;
        else if (!strcmp(line, "server")) free(s->server), s->server = value;
        else if (!strcmp(line, "dll")) free(s->dll), s->dll = value;
        else if (!strcmp(line, "env")) {
            char **grown = (char **)realloc(s->env, (s->n_env + 1) * sizeof *grown);
            if (!grown) { free(value); break; }
            s->env = grown;
            s->env[s->n_env++] = value;
        } else
            free(value);
    }
    fclose(f);
    if (!s->wine || !s->server || !s->dll) {
        snprintf(problem, size, "%s lacks wine=, server= or dll=", path);
        return 0;
    }
    return 1;
}

/* a Unix path as Wine's drive Z: sees it */
static char *windows_path(const char *path) {
    size_t n = strlen(path);
    char *out = (char *)malloc(n + 3);
    if (!out) return NULL;
    out[0] = 'Z';
    out[1] = ':';
    for (size_t i = 0; i <= n; i++) out[i + 2] = path[i] == '/' ? '\\' : path[i];
    return out;
}

/* file:///tmp/x -> file:///Z:/tmp/x (Wine's drive Z: is the Unix root) */
static char *windows_uri(const char *uri) {
    if (!uri) return NULL;
    const char *path = NULL;
    if (!strncmp(uri, "file:///", 8)) path = uri + 7;
    else if (!strncmp(uri, "file:/", 6)) path = uri + 5;
    if (!path) return strdup(uri);
    char *out = (char *)malloc(strlen(path) + 16);
    if (!out) return NULL;
    sprintf(out, "file:///Z:%s", path);
    return out;
}

/* the settings, read when the library is loaded (or why they could not be) */
static Settings settings;
static int settings_read;
static char settings_problem[4200];

__attribute__((constructor)) static void load_settings(void) {
    settings_read = read_settings(&settings, settings_problem, sizeof settings_problem);
}

__attribute__((destructor)) static void unload_settings(void) { free_settings(&settings); }

/* the server under Wine, its input and output on two pipes */
static int start_server(Bridge *b, const Settings *s, char *problem, size_t size) {
    int to[2], from[2];
    char *dll = windows_path(s->dll);
    size_t n_environ = 0;
    while (environ[n_environ]) n_environ++;
    char **envp = (char **)calloc(n_environ + s->n_env + 1, sizeof *envp);
    if (!dll || !envp || pipe2(to, O_CLOEXEC) || pipe2(from, O_CLOEXEC)) {
        snprintf(problem, size, "cannot start the server: %s", strerror(errno));
        free(dll);
        free(envp);
        return 0;
    }
    size_t k = 0;
    for (size_t i = 0; i < s->n_env; i++) envp[k++] = s->env[i];
    for (size_t i = 0; i < n_environ; i++) { /* the settings' variables win */
        int overridden = 0;
        for (size_t j = 0; j < s->n_env; j++) {
            size_t len = strcspn(s->env[j], "=");
            if (!strncmp(environ[i], s->env[j], len) && environ[i][len] == '=') overridden = 1;
        }
        if (!overridden) envp[k++] = environ[i];
    }
    char *argv[] = {s->wine, s->server, dll, NULL};
    int main_thread = getpid() == (pid_t)syscall(SYS_gettid);
    pid_t pid = fork();
    if (pid == 0) { /* only async-signal-safe calls until exec */
        if (main_thread) prctl(PR_SET_PDEATHSIG, SIGKILL); /* dies with its parent */
        dup2(to[0], 0);
        dup2(from[1], 1);
#ifdef SYS_close_range
        if (syscall(SYS_close_range, 3, ~0U, 0) != 0)
#endif
        {
            long last = sysconf(_SC_OPEN_MAX);
            for (int fd = 3; fd < (last > 0 && last < 65536 ? last : 65536); fd++) close(fd);
        }
        execve(s->wine, argv, envp);
        _exit(127);
    }
    int err = errno;
    close(to[0]);
    close(from[1]);
    free(dll);
    free(envp);
    if (pid < 0) {
        close(to[1]);
        close(from[0]);
        snprintf(problem, size, "cannot start the server: %s", strerror(err));
        return 0;
    }
    b->pid = pid;
    b->to = to[1];
    b->from = from[0];
    return 1;
}

static void stop_server(Bridge *b) {
    if (b->to >= 0) close(b->to);
    if (b->from >= 0) close(b->from);
    b->to = b->from = -1;
    if (b->pid > 0) { /* it ends on end of input; killed when it does not within 5 s */
        int status;
        for (int i = 0; i < 500; i++) {
            if (waitpid(b->pid, &status, WNOHANG) != 0) {
                b->pid = -1;
                return;
            }
            struct timespec pause = {0, 10000000};
            nanosleep(&pause, NULL);
        }
        kill(b->pid, SIGKILL);
        waitpid(b->pid, &status, 0);
        b->pid = -1;
    }
}

static void free_strings(Bridge *b) {
    for (size_t i = 0; i < b->n_strings; i++) free(b->strings[i]);
    free(b->strings);
    b->strings = NULL;
    b->n_strings = 0;
}

/* n strings of a reply, kept in the instance until the next call that returns strings
 * (FMI: they stay valid until then); `status` unless the reply is short */
static fmi2Status take_strings(Bridge *b, Reader *r, size_t n, fmi2String out[],
                               fmi2Status status) {
    free_strings(b);
    b->strings = (char **)calloc(n ? n : 1, sizeof *b->strings);
    if (!b->strings) return fmi2Fatal;
    b->n_strings = n;
    for (size_t i = 0; i < n; i++) out[i] = rd_str(r, &b->strings[i]);
    return r->failed ? fmi2Fatal : status;
}

static void free_bridge(Bridge *b) {
    stop_server(b);
    free_strings(b);
    free(b->reply);
    free(b->pending.data);
    free(b->ops);
    free(b->name);
    free(b);
}

/* FMI 2.0 functions ------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *callbacks,
                              fmi2Boolean visible, fmi2Boolean logging) {
    Bridge *b = (Bridge *)calloc(1, sizeof *b);
    if (!b) return NULL;
    b->to = b->from = b->pid = -1;
    if (callbacks) b->callbacks = *callbacks;
    b->name = strdup(name ? name : "");
    char problem[4200];
    if (!settings_read || !start_server(b, &settings, problem, sizeof problem)) {
        say(callbacks, name, fmi2Error, "logStatusError",
            settings_read ? problem : settings_problem);
        free_bridge(b);
        return NULL;
    }
    Reader r = {0};
    if (call(b, OP_HELLO, NULL, &r) != fmi2OK) {
        free_bridge(b);
        return NULL;
    }
    uint32_t protocol = rd_u32(&r);
    int32_t loaded = rd_i32(&r);
    char *why;
    rd_str(&r, &why);
    if (r.failed || protocol != BRIDGE_PROTOCOL || !loaded) {
        sayf(b, fmi2Error, "railval bridge: %s",
             r.failed || protocol != BRIDGE_PROTOCOL ? "the server speaks another protocol"
                                                     : (why ? why : "the DLL did not load"));
        free(why);
        free_bridge(b);
        return NULL;
    }
    free(why);
    char *uri = windows_uri(resources);
    Buffer args = {0};
    buf_str(&args, name);
    buf_i32(&args, type);
    buf_str(&args, guid);
    buf_str(&args, uri);
    buf_i32(&args, visible);
    buf_i32(&args, logging);
    fmi2Status status = call(b, OP_INSTANTIATE, &args, NULL);
    free(args.data);
    free(uri);
    if (status != fmi2OK) {
        free_bridge(b);
        return NULL;
    }
    return b;
}

void fmi2FreeInstance(fmi2Component c) {
    Bridge *b = (Bridge *)c;
    if (!b) return;
    call(b, OP_FREE_INSTANCE, NULL, NULL);
    free_bridge(b);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
    Buffer args = {0};
    buf_i32(&args, on);
    buf_u32(&args, (uint32_t)n);
    for (size_t i = 0; i < n; i++) buf_str(&args, categories[i]);
    return call_into(c, OP_SET_DEBUG_LOGGING, &args, NULL, 0);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    Buffer args = {0};
    buf_i32(&args, tol_defined);
    buf_f64(&args, tol);
    buf_f64(&args, start);
    buf_i32(&args, stop_defined);
    buf_f64(&args, stop);
    return call_into(c, OP_SETUP_EXPERIMENT, &args, NULL, 0);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return simple(c, OP_ENTER_INITIALIZATION_MODE); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return simple(c, OP_EXIT_INITIALIZATION_MODE); }
fmi2Status fmi2Terminate(fmi2Component c) { return simple(c, OP_TERMINATE); }
fmi2Status fmi2Reset(fmi2Component c) { return simple(c, OP_RESET); }
fmi2Status fmi2EnterEventMode(fmi2Component c) { return simple(c, OP_ENTER_EVENT_MODE); }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return simple(c, OP_ENTER_CONTINUOUS_TIME_MODE); }
fmi2Status fmi2CancelStep(fmi2Component c) { return simple(c, OP_CANCEL_STEP); }

/* value references, then (for a set) the values; the reply's values copied to `out` */
static fmi2Status values(fmi2Component c, uint32_t op, const fmi2ValueReference vr[], size_t n,
                         const void *in, size_t item, void *out) {
    Buffer args = {0};
    buf_u32(&args, (uint32_t)n);
    buf_put(&args, vr, n * sizeof *vr);
    if (in) buf_put(&args, in, n * item);
    return in ? defer_free(c, op, &args) : call_into(c, op, &args, out, n * item);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    return values(c, OP_GET_REAL, vr, n, NULL, sizeof *v, v);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    return values(c, OP_GET_INTEGER, vr, n, NULL, sizeof *v, v);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    return values(c, OP_GET_BOOLEAN, vr, n, NULL, sizeof *v, v);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    return values(c, OP_SET_REAL, vr, n, v, sizeof *v, NULL);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    return values(c, OP_SET_INTEGER, vr, n, v, sizeof *v, NULL);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    return values(c, OP_SET_BOOLEAN, vr, n, v, sizeof *v, NULL);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Bridge *b = (Bridge *)c;
    Buffer args = {0};
    buf_u32(&args, (uint32_t)n);
    buf_put(&args, vr, n * sizeof *vr);
    Reader r = {0};
    fmi2Status status = call(b, OP_GET_STRING, &args, &r);
    free(args.data);
    return status > fmi2Warning ? status : take_strings(b, &r, n, v, status);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Buffer args = {0};
    buf_u32(&args, (uint32_t)n);
    buf_put(&args, vr, n * sizeof *vr);
    for (size_t i = 0; i < n; i++) buf_str(&args, v[i]);
    return call_into(c, OP_SET_STRING, &args, NULL, 0);
}

/* an FMU state lives in the server: the client holds its address there as a token */
static fmi2Status state(fmi2Component c, uint32_t op, uint64_t token, uint64_t *out) {
    Buffer args = {0};
    buf_u64(&args, token);
    Reader r = {0};
    fmi2Status status = call((Bridge *)c, op, &args, &r);
    free(args.data);
    if (out && status <= fmi2Warning) *out = rd_u64(&r);
    return r.failed ? fmi2Fatal : status;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    uint64_t token = (uint64_t)(uintptr_t)*s;
    fmi2Status status = state(c, OP_GET_FMU_STATE, token, &token);
    *s = (fmi2FMUstate)(uintptr_t)token;
    return status;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    return state(c, OP_SET_FMU_STATE, (uint64_t)(uintptr_t)s, NULL);
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    uint64_t token = (uint64_t)(uintptr_t)*s;
    fmi2Status status = state(c, OP_FREE_FMU_STATE, token, &token);
    *s = (fmi2FMUstate)(uintptr_t)token;
    return status;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    uint64_t n = 0;
    fmi2Status status = state(c, OP_SERIALIZED_FMU_STATE_SIZE, (uint64_t)(uintptr_t)s, &n);
    *size = (size_t)n;
    return status;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte bytes[], size_t size) {
    Buffer args = {0};
    buf_u64(&args, (uint64_t)(uintptr_t)s);
    buf_u64(&args, (uint64_t)size);
    return call_into(c, OP_SERIALIZE_FMU_STATE, &args, bytes, size);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *s) {
    Buffer args = {0};
    buf_u64(&args, (uint64_t)(uintptr_t)*s);
    buf_u64(&args, (uint64_t)size);
    buf_put(&args, bytes, size);
    Reader r = {0};
    fmi2Status status = call((Bridge *)c, OP_DESERIALIZE_FMU_STATE, &args, &r);
    free(args.data);
    if (status <= fmi2Warning) *s = (fmi2FMUstate)(uintptr_t)rd_u64(&r);
    return r.failed ? fmi2Fatal : status;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknown[],
                                        size_t n_unknown, const fmi2ValueReference known[],
                                        size_t n_known, const fmi2Real seed[], fmi2Real out[]) {
    Buffer args = {0};
    buf_u32(&args, (uint32_t)n_unknown);
    buf_put(&args, unknown, n_unknown * sizeof *unknown);
    buf_u32(&args, (uint32_t)n_known);
    buf_put(&args, known, n_known * sizeof *known);
    buf_put(&args, seed, n_known * sizeof *seed);
    return call_into(c, OP_GET_DIRECTIONAL_DERIVATIVE, &args, out, n_unknown * sizeof *out);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Buffer args = {0};
    buf_i32(&args, info->newDiscreteStatesNeeded);
    buf_i32(&args, info->terminateSimulation);
    buf_i32(&args, info->nominalsOfContinuousStatesChanged);
    buf_i32(&args, info->valuesOfContinuousStatesChanged);
    buf_i32(&args, info->nextEventTimeDefined);
    buf_f64(&args, info->nextEventTime);
    Reader r = {0};
    fmi2Status status = call((Bridge *)c, OP_NEW_DISCRETE_STATES, &args, &r);
    free(args.data);
    if (status <= fmi2Warning) {
        info->newDiscreteStatesNeeded = rd_i32(&r);
        info->terminateSimulation = rd_i32(&r);
        info->nominalsOfContinuousStatesChanged = rd_i32(&r);
        info->valuesOfContinuousStatesChanged = rd_i32(&r);
        info->nextEventTimeDefined = rd_i32(&r);
        info->nextEventTime = rd_f64(&r);
    }
    return r.failed ? fmi2Fatal : status;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_prior,
                                       fmi2Boolean *enter_event, fmi2Boolean *terminate) {
    Buffer args = {0};
    buf_i32(&args, no_prior);
    Reader r = {0};
    fmi2Status status = call((Bridge *)c, OP_COMPLETED_INTEGRATOR_STEP, &args, &r);
    free(args.data);
    if (status <= fmi2Warning) {
        *enter_event = rd_i32(&r);
        *terminate = rd_i32(&r);
    }
    return r.failed ? fmi2Fatal : status;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    Buffer args = {0};
    buf_f64(&args, t);
    return defer_free(c, OP_SET_TIME, &args);
}

/* n reals to the FMU (in) or from it (out) */
static fmi2Status reals(fmi2Component c, uint32_t op, size_t n, const fmi2Real *in, fmi2Real *out) {
    Buffer args = {0};
    buf_u32(&args, (uint32_t)n);
    if (in) buf_put(&args, in, n * sizeof *in);
    return in ? defer_free(c, op, &args) : call_into(c, op, &args, out, n * sizeof *out);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    return reals(c, OP_SET_CONTINUOUS_STATES, n, x, NULL);
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    return reals(c, OP_GET_DERIVATIVES, n, NULL, dx);
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
    return reals(c, OP_GET_EVENT_INDICATORS, n, NULL, z);
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    return reals(c, OP_GET_CONTINUOUS_STATES, n, NULL, x);
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    return reals(c, OP_GET_NOMINALS_OF_CONTINUOUS_STATES, n, NULL, x);
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    Buffer args = {0};
    buf_u32(&args, (uint32_t)n);
    buf_put(&args, vr, n * sizeof *vr);
    buf_put(&args, order, n * sizeof *order);
    buf_put(&args, v, n * sizeof *v);
    return call_into(c, OP_SET_REAL_INPUT_DERIVATIVES, &args, NULL, 0);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    Buffer args = {0};
    buf_u32(&args, (uint32_t)n);
    buf_put(&args, vr, n * sizeof *vr);
    buf_put(&args, order, n * sizeof *order);
    return call_into(c, OP_GET_REAL_OUTPUT_DERIVATIVES, &args, v, n * sizeof *v);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Buffer args = {0};
    buf_f64(&args, t);
    buf_f64(&args, h);
    buf_i32(&args, no_prior);
    return call_into(c, OP_DO_STEP, &args, NULL, 0);
}

/* the status queries: kind in, one value out (`size` bytes, or a string) */
static fmi2Status status_of(fmi2Component c, uint32_t op, fmi2StatusKind kind, Reader *r) {
    Buffer args = {0};
    buf_i32(&args, (int32_t)kind);
    fmi2Status status = call((Bridge *)c, op, &args, r);
    free(args.data);
    return status;
}

_Static_assert(sizeof(fmi2Status) == sizeof(int32_t), "fmi2Status travels as an int32");

/* a status query's value (4 or 8 bytes) copied to `value` */
static fmi2Status status_into(fmi2Component c, uint32_t op, fmi2StatusKind kind, void *value,
                              size_t size) {
    Buffer args = {0};
    buf_i32(&args, (int32_t)kind);
    return call_into(c, op, &args, value, size);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Status *value) {
    return status_into(c, OP_GET_STATUS, kind, value, sizeof(int32_t)); /* an int-sized enum */
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value) {
    return status_into(c, OP_GET_REAL_STATUS, kind, value, sizeof *value);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Integer *value) {
    return status_into(c, OP_GET_INTEGER_STATUS, kind, value, sizeof *value);
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value) {
    return status_into(c, OP_GET_BOOLEAN_STATUS, kind, value, sizeof *value);
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind, fmi2String *value) {
    Bridge *b = (Bridge *)c;
    Reader r = {0};
    fmi2Status status = status_of(c, OP_GET_STRING_STATUS, kind, &r);
    return status > fmi2Warning ? status : take_strings(b, &r, 1, value, status);
}
