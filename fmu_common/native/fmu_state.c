/*
 * fmu_state.c - the FMU state of the shared FMI 2.0 layer: get, set, free, serialize.
 *
 * An FMU state is the serialized form itself, so that getting, setting and serializing are
 * one code path. Its bytes, in native byte order (a state is meant for the same build on
 * the same kind of machine, as FMI's serialized state is):
 *   "FTSCFMU2"                          8 bytes, the magic
 *   format version                      uint32 (FORMAT_VERSION)
 *   phase                               uint32
 *   total size                          uint64, every byte including the checksum
 *   GUID                                40 bytes, NUL-padded: the model and its build
 *   start, expected, first step, last   4 doubles (the layer's times)
 *   values                              by value reference: Real 8 bytes, Integer and
 *                                       Boolean 4, String uint32 length + bytes
 *   core size, core                     uint64 (0: no core yet) + the model's state bytes
 *   checksum                            uint64 FNV-1a of every byte before it
 * A state that is cut short, longer, of another model, build or version, or corrupted is
 * refused with fmi2Error and leaves the instance as it was.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_instance.h"

#define MAGIC "FTSCFMU2"
#define MAGIC_SIZE 8
#define GUID_SIZE 40
#define FORMAT_VERSION 1u
#define HEADER_SIZE (MAGIC_SIZE + 4 + 4 + 8 + GUID_SIZE)
#define STATE_TAG 0x46545343u /* marks our FmuState objects: "FTSC" */

typedef struct {
    uint32_t tag;
    size_t size;
    unsigned char bytes[]; /* the serialized form */
} FmuState;

static uint64_t fnv1a(const unsigned char *p, size_t n) {
    uint64_t h = 1469598103934665603u;
    size_t i;
    for (i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211u;
    return h;
}

static int has_core(FmuPhase phase) {
    return (phase & (PHASE_STEPPING | PHASE_STEP_FAILED | PHASE_TERMINATED)) != 0;
}

/* ---- writing ------------------------------------------------------------------------ */

static unsigned char *put(unsigned char *p, const void *data, size_t n) {
    if (p != NULL) memcpy(p, data, n);
    return p ? p + n : NULL;
}

/* Bytes of the state of inst now (out == NULL: only count them). */
static size_t write_state(const FmuInstance *inst, unsigned char *out) {
    const FmuModel *m = &FMU_MODEL;
    const uint32_t version = FORMAT_VERSION, phase = (uint32_t)inst->phase;
    const double times[4] = {inst->start_time, inst->expected_time, inst->first_step,
                             inst->last_successful};
    const uint64_t core_size = has_core(inst->phase) ? m->state_size(inst->core) : 0;
    char guid[GUID_SIZE] = {0};
    uint64_t total = HEADER_SIZE + sizeof times + 8 + core_size + 8;
    unsigned char *p = out;
    size_t i;
    for (i = 0; i < m->n_variables; ++i) {
        const FmuType t = m->variables[i].type;
        total += t == FMU_REAL ? 8 : t == FMU_STRING ? 4 + strlen(inst->values[i].string) : 4;
    }
    if (out == NULL) return (size_t)total;
    strncpy(guid, m->guid, GUID_SIZE - 1);
    p = put(p, MAGIC, MAGIC_SIZE);
    p = put(p, &version, 4);
    p = put(p, &phase, 4);
    p = put(p, &total, 8);
    p = put(p, guid, GUID_SIZE);
    p = put(p, times, sizeof times);
    for (i = 0; i < m->n_variables; ++i) {
        const FmuValue *v = &inst->values[i];
        const FmuType t = m->variables[i].type;
        if (t == FMU_REAL) {
            p = put(p, &v->real, 8);
        } else if (t == FMU_STRING) {
            const uint32_t n = (uint32_t)strlen(v->string);
            p = put(put(p, &n, 4), v->string, n);
        } else {
            const int32_t x = v->integer;
            p = put(p, &x, 4);
        }
    }
    p = put(p, &core_size, 8);
    if (core_size > 0) p += m->state_save(inst->core, p, (size_t)core_size);
    {
        const uint64_t sum = fnv1a(out, (size_t)(p - out));
        put(p, &sum, 8);
    }
    return (size_t)total;
}

/* ---- reading ------------------------------------------------------------------------- */

typedef struct {
    const unsigned char *p, *end;
} Reader;

static int take(Reader *r, void *out, size_t n) {
    if ((size_t)(r->end - r->p) < n) return -1;
    memcpy(out, r->p, n);
    r->p += n;
    return 0;
}

/* The state's contents, checked (0), or why it does not fit (a sentence, logged). */
typedef struct {
    uint32_t phase;
    double times[4];
    FmuValue *values;
    const unsigned char *core;
    uint64_t core_size;
} Parsed;

static const char *parse(const unsigned char *bytes, size_t size, Parsed *out) {
    const FmuModel *m = &FMU_MODEL;
    Reader r;
    char magic[MAGIC_SIZE], guid[GUID_SIZE];
    uint32_t version = 0;
    uint64_t total = 0, sum = 0;
    size_t i;
    memset(out, 0, sizeof *out);
    if (bytes == NULL) return "the state is NULL.";
    if (size < HEADER_SIZE + 8) return "the state is shorter than its header.";
    r.p = bytes;
    r.end = bytes + size;
    take(&r, magic, MAGIC_SIZE);
    take(&r, &version, 4);
    take(&r, &out->phase, 4);
    take(&r, &total, 8);
    take(&r, guid, GUID_SIZE);
    if (memcmp(magic, MAGIC, MAGIC_SIZE) != 0) return "the bytes are not an FMU state.";
    if (version != FORMAT_VERSION) return "the state has another format version.";
    if (total != size) return "the state's size is not the size it records (cut or padded).";
    if (strncmp(guid, m->guid, GUID_SIZE) != 0) return "the state is of another model or build.";
    memcpy(&sum, bytes + size - 8, 8);
    if (fnv1a(bytes, size - 8) != sum) return "the state's checksum does not match (corrupted).";
    r.end = bytes + size - 8;
    if (take(&r, out->times, sizeof out->times) != 0) return "the state is cut short.";
    out->values = (FmuValue *)calloc(m->n_variables, sizeof(FmuValue));
    if (out->values == NULL) return "no memory.";
    for (i = 0; i < m->n_variables; ++i) {
        FmuValue *v = &out->values[i];
        const FmuType t = m->variables[i].type;
        int32_t x = 0;
        uint32_t n = 0;
        if (t == FMU_REAL) {
            if (take(&r, &v->real, 8) != 0) return "the state is cut short.";
        } else if (t == FMU_STRING) {
            if (take(&r, &n, 4) != 0 || (size_t)(r.end - r.p) < n) return "the state is cut short.";
            if ((v->string = (char *)malloc((size_t)n + 1)) == NULL) return "no memory.";
            take(&r, v->string, n);
            v->string[n] = '\0';
        } else {
            if (take(&r, &x, 4) != 0) return "the state is cut short.";
            v->integer = x;
        }
    }
    for (i = 0; i < m->n_variables; ++i)
        if (out->values[i].string == NULL && (out->values[i].string = fmu_strdup("")) == NULL)
            return "no memory.";
    if (take(&r, &out->core_size, 8) != 0 || (uint64_t)(r.end - r.p) != out->core_size)
        return "the state's core does not have the recorded size.";
    out->core = r.p;
    if ((out->core_size > 0) != has_core((FmuPhase)out->phase) ||
        (out->phase & (out->phase - 1)) != 0 || out->phase > PHASE_ERROR || out->phase == 0)
        return "the state records an impossible phase.";
    return NULL;
}

/* Nonzero if the parameters of a and b are equal (bitwise for Reals). */
static int same_parameters(const FmuValue *a, const FmuValue *b) {
    size_t i;
    for (i = 0; i < FMU_MODEL.n_variables; ++i) {
        if (FMU_MODEL.variables[i].causality != FMU_PARAMETER) continue;
        if (memcmp(&a[i].real, &b[i].real, sizeof(double)) != 0 ||
            a[i].integer != b[i].integer || strcmp(a[i].string, b[i].string) != 0)
            return 0;
    }
    return 1;
}

/* Apply a parsed state to inst: 0, or -1 with inst unchanged (logged). */
static int apply(FmuInstance *inst, Parsed *s) {
    void *core = NULL;
    if (s->core_size > 0) {
        const int reuse = inst->core != NULL && same_parameters(inst->values, s->values);
        inst->message[0] = '\0';
        if (reuse) {
            core = inst->core;
        } else if (FMU_MODEL.check(s->values, fmu_collect, inst) == 0) {
            core = FMU_MODEL.create(s->values, fmu_collect, inst);
        }
        if (core == NULL || FMU_MODEL.state_load(core, s->core, (size_t)s->core_size,
                                                 fmu_collect, inst) != FMU_MODEL_OK) {
            if (core != NULL && !reuse) FMU_MODEL.destroy(core);
            fmu_log(inst, fmi2Error, "fmi2SetFMUstate: the state does not fit: %s",
                    inst->message[0] ? inst->message : "no memory.");
            return -1;
        }
        if (!reuse && inst->core != NULL) FMU_MODEL.destroy(inst->core);
    } else if (inst->core != NULL) {
        FMU_MODEL.destroy(inst->core);
    }
    inst->core = core;
    fmu_free_values(inst->values);
    inst->values = s->values;
    s->values = NULL;
    inst->phase = (FmuPhase)s->phase;
    inst->start_time = s->times[0];
    inst->expected_time = s->times[1];
    inst->first_step = s->times[2];
    inst->last_successful = s->times[3];
    return 0;
}

static FmuState *new_state(size_t size) {
    FmuState *s = (FmuState *)malloc(sizeof(FmuState) + size);
    if (s != NULL) {
        s->tag = STATE_TAG;
        s->size = size;
    }
    return s;
}

static const FmuState *our_state(const FmuInstance *inst, fmi2FMUstate state, const char *fn) {
    const FmuState *s = (const FmuState *)state;
    if (s == NULL || s->tag != STATE_TAG) {
        fmu_log(inst, fmi2Error, "%s: the FMU state is NULL or not one of this FMU's.", fn);
        return NULL;
    }
    return s;
}

/* ---- the FMI functions ----------------------------------------------------------------- */

/* fmi2GetFMUstate: fmi2OK, *FMUstate a new state (or the one it pointed to, overwritten);
 * fmi2Error for NULL arguments or no memory. */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    FmuInstance *inst = fmu_state_guard(c);
    FmuState *s;
    size_t size;
    if (inst == NULL) return fmi2Error;
    if (FMUstate == NULL) {
        fmu_log(inst, fmi2Error, "fmi2GetFMUstate: the FMUstate pointer is NULL.");
        return fmi2Error;
    }
    size = write_state(inst, NULL);
    s = new_state(size);
    if (s == NULL) {
        fmu_log(inst, fmi2Error, "fmi2GetFMUstate: no memory.");
        return fmi2Error;
    }
    write_state(inst, s->bytes);
    if (*FMUstate != NULL && ((FmuState *)*FMUstate)->tag == STATE_TAG) {
        ((FmuState *)*FMUstate)->tag = 0;
        free(*FMUstate);
    }
    *FMUstate = s;
    return fmi2OK;
}

/* fmi2SetFMUstate: fmi2OK, the instance as it was when the state was taken; fmi2Error for a
 * NULL or foreign state, or one whose core does not fit (the instance unchanged). */
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    FmuInstance *inst = fmu_state_guard(c);
    const FmuState *s;
    Parsed parsed;
    const char *why;
    int failed;
    if (inst == NULL || (s = our_state(inst, FMUstate, "fmi2SetFMUstate")) == NULL)
        return fmi2Error;
    why = parse(s->bytes, s->size, &parsed);
    if (why != NULL) fmu_log(inst, fmi2Error, "fmi2SetFMUstate: %s", why);
    failed = why != NULL || apply(inst, &parsed) != 0;
    fmu_free_values(parsed.values);
    return failed ? fmi2Error : fmi2OK;
}

/* fmi2FreeFMUstate: fmi2OK, *FMUstate NULL (a NULL state is allowed); fmi2Error for a NULL
 * pointer or a state that is not one of this FMU's. */
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    FmuInstance *inst = fmu_state_guard(c);
    FmuState *s;
    if (inst == NULL) return fmi2Error;
    if (FMUstate == NULL) {
        fmu_log(inst, fmi2Error, "fmi2FreeFMUstate: the FMUstate pointer is NULL.");
        return fmi2Error;
    }
    if (*FMUstate == NULL) return fmi2OK;
    if (our_state(inst, *FMUstate, "fmi2FreeFMUstate") == NULL) return fmi2Error;
    s = (FmuState *)*FMUstate;
    s->tag = 0;
    free(s);
    *FMUstate = NULL;
    return fmi2OK;
}

/* fmi2SerializedFMUstateSize: fmi2OK; fmi2Error for NULL arguments or a foreign state. */
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    FmuInstance *inst = fmu_state_guard(c);
    const FmuState *s;
    if (inst == NULL || (s = our_state(inst, FMUstate, "fmi2SerializedFMUstateSize")) == NULL)
        return fmi2Error;
    if (size == NULL) {
        fmu_log(inst, fmi2Error, "fmi2SerializedFMUstateSize: the size pointer is NULL.");
        return fmi2Error;
    }
    *size = s->size;
    return fmi2OK;
}

/* fmi2SerializeFMUstate: fmi2OK; fmi2Error for NULL arguments, a foreign state or a buffer
 * of another size than fmi2SerializedFMUstateSize gave. */
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    FmuInstance *inst = fmu_state_guard(c);
    const FmuState *s;
    if (inst == NULL || (s = our_state(inst, FMUstate, "fmi2SerializeFMUstate")) == NULL)
        return fmi2Error;
    if (serializedState == NULL || size != s->size) {
        fmu_log(inst, fmi2Error, "fmi2SerializeFMUstate: the buffer is NULL or not of the "
                "serialized size (%lu bytes).", (unsigned long)s->size);
        return fmi2Error;
    }
    memcpy(serializedState, s->bytes, s->size);
    return fmi2OK;
}

/* fmi2DeSerializeFMUstate: fmi2OK, *FMUstate a new state; fmi2Error for NULL arguments,
 * bytes that are not a whole, uncorrupted state of this model, build and format version,
 * or no memory. The instance is not changed (fmi2SetFMUstate applies the state). */
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    FmuInstance *inst = fmu_state_guard(c);
    Parsed parsed;
    const char *why;
    FmuState *s;
    if (inst == NULL) return fmi2Error;
    if (FMUstate == NULL) {
        fmu_log(inst, fmi2Error, "fmi2DeSerializeFMUstate: the FMUstate pointer is NULL.");
        return fmi2Error;
    }
    why = parse((const unsigned char *)serializedState, size, &parsed);
    fmu_free_values(parsed.values);
    if (why != NULL) {
        fmu_log(inst, fmi2Error, "fmi2DeSerializeFMUstate: %s", why);
        return fmi2Error;
    }
    if ((s = new_state(size)) == NULL) {
        fmu_log(inst, fmi2Error, "fmi2DeSerializeFMUstate: no memory.");
        return fmi2Error;
    }
    memcpy(s->bytes, serializedState, size);
    *FMUstate = s;
    return fmi2OK;
}
