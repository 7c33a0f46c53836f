/* railval's Windows bridge: the messages between the client (a Linux FMI 2.0 library
 * that railval loads in place of a Windows FMU's binary) and the server (a Windows
 * program run under Wine that loads the FMU's DLL and makes the calls).
 *
 * They talk over the server's standard input and output, two anonymous pipes: nothing
 * listens on a network port, and each FMU instance has its own server process.
 *
 * Request:  uint32 op, uint32 size, then size bytes of arguments.
 * Reply:    uint32 kind, uint32 size, then size bytes. kind REPLY_RESULT ends the call
 *           (payload: int32 fmi2Status, then the call's outputs); kind REPLY_LOG is a log
 *           message of the FMU made during the call (int32 status, category, message as
 *           NUL-terminated strings), passed on to the caller's logger; more may follow.
 * Numbers are in the byte order of the machine (client and server run on the same one).
 */
#ifndef RAILVAL_BRIDGE_H
#define RAILVAL_BRIDGE_H

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define BRIDGE_PROTOCOL 1

enum {
    OP_HELLO = 1, /* -> protocol number, whether the DLL loaded, and why not */
    OP_INSTANTIATE,
    OP_FREE_INSTANCE,
    OP_SET_DEBUG_LOGGING,
    OP_SETUP_EXPERIMENT,
    OP_ENTER_INITIALIZATION_MODE,
    OP_EXIT_INITIALIZATION_MODE,
    OP_TERMINATE,
    OP_RESET,
    OP_GET_REAL,
    OP_GET_INTEGER,
    OP_GET_BOOLEAN,
    OP_GET_STRING,
    OP_SET_REAL,
    OP_SET_INTEGER,
    OP_SET_BOOLEAN,
    OP_SET_STRING,
    OP_GET_FMU_STATE,
    OP_SET_FMU_STATE,
    OP_FREE_FMU_STATE,
    OP_SERIALIZED_FMU_STATE_SIZE,
    OP_SERIALIZE_FMU_STATE,
    OP_DESERIALIZE_FMU_STATE,
    OP_GET_DIRECTIONAL_DERIVATIVE,
    OP_ENTER_EVENT_MODE,
    OP_NEW_DISCRETE_STATES,
    OP_ENTER_CONTINUOUS_TIME_MODE,
    OP_COMPLETED_INTEGRATOR_STEP,
    OP_SET_TIME,
    OP_SET_CONTINUOUS_STATES,
    OP_GET_DERIVATIVES,
    OP_GET_EVENT_INDICATORS,
    OP_GET_CONTINUOUS_STATES,
    OP_GET_NOMINALS_OF_CONTINUOUS_STATES,
    OP_SET_REAL_INPUT_DERIVATIVES,
    OP_GET_REAL_OUTPUT_DERIVATIVES,
    OP_DO_STEP,
    OP_CANCEL_STEP,
    OP_GET_STATUS,
    OP_GET_REAL_STATUS,
    OP_GET_INTEGER_STATUS,
    OP_GET_BOOLEAN_STATUS,
    OP_GET_STRING_STATUS,
    OP_COUNT
};

enum { REPLY_RESULT = 1, REPLY_LOG = 2 };

/* A growing byte buffer for writing a message, and a cursor for reading one. */
typedef struct {
    unsigned char *data;
    size_t size, capacity;
    int failed; /* out of memory */
} Buffer;

typedef struct {
    const unsigned char *data;
    size_t size, at;
    int failed; /* read past the end */
} Reader;

static inline void buf_put(Buffer *b, const void *data, size_t n) {
    if (b->failed) return;
    if (b->size + n > b->capacity) {
        size_t capacity = b->capacity ? b->capacity : 256;
        while (capacity < b->size + n) capacity *= 2;
        unsigned char *grown = (unsigned char *)realloc(b->data, capacity);
        if (!grown) {
            b->failed = 1;
            return;
        }
        b->data = grown;
        b->capacity = capacity;
    }
    if (n) memcpy(b->data + b->size, data, n);
    b->size += n;
}

static inline void buf_u32(Buffer *b, uint32_t v) { buf_put(b, &v, sizeof v); }
static inline void buf_i32(Buffer *b, int32_t v) { buf_put(b, &v, sizeof v); }
static inline void buf_u64(Buffer *b, uint64_t v) { buf_put(b, &v, sizeof v); }
static inline void buf_f64(Buffer *b, double v) { buf_put(b, &v, sizeof v); }
static inline void buf_str(Buffer *b, const char *s) {
    /* a NULL string travels as length 0xFFFFFFFF */
    if (!s) {
        buf_u32(b, 0xFFFFFFFFu);
        return;
    }
    uint32_t n = (uint32_t)strlen(s);
    buf_u32(b, n);
    buf_put(b, s, n);
}

static inline const void *rd_take(Reader *r, size_t n) {
    if (r->failed || r->size - r->at < n) {
        r->failed = 1;
        return NULL;
    }
    const void *p = r->data + r->at;
    r->at += n;
    return p;
}

/* a number of `type` read from the message (0 past its end) */
#define READ_NUMBER(name, type)                                                           \
    static inline type name(Reader *r) {                                                  \
        type v = 0;                                                                       \
        const void *p = rd_take(r, sizeof v);                                             \
        if (p) memcpy(&v, p, sizeof v);                                                   \
        return v;                                                                         \
    }
READ_NUMBER(rd_u32, uint32_t)
READ_NUMBER(rd_i32, int32_t)
READ_NUMBER(rd_u64, uint64_t)
READ_NUMBER(rd_f64, double)

/* a string as a pointer into the message (copied, NUL-terminated, into *store, which the
 * caller frees); NULL for a NULL string */
static inline const char *rd_str(Reader *r, char **store) {
    uint32_t n = rd_u32(r);
    *store = NULL;
    if (n == 0xFFFFFFFFu || r->failed) return NULL;
    const void *p = rd_take(r, n);
    if (!p) return NULL;
    *store = (char *)malloc((size_t)n + 1);
    if (!*store) {
        r->failed = 1;
        return NULL;
    }
    memcpy(*store, p, n);
    (*store)[n] = '\0';
    return *store;
}
/* n items of `item` bytes each, copied into fresh memory (the caller frees it) */
static inline void *rd_array(Reader *r, size_t n, size_t item) {
    if (n > ((size_t)-1) / (item ? item : 1)) {
        r->failed = 1;
        return NULL;
    }
    const void *p = rd_take(r, n * item);
    void *copy = malloc(n && item ? n * item : 1);
    if (!p || !copy) {
        free(copy);
        r->failed = 1;
        return NULL;
    }
    if (n) memcpy(copy, p, n * item);
    return copy;
}

#endif
