/*
 * fmi2_cs.c - the shared FMI 2.0 co-simulation layer of the project's native FMUs.
 *
 * The C counterpart of fmu_common/slave.py (TableSlave): one instance struct that owns
 * everything (no global mutable state, so instances are independent and may run on
 * different threads), the call-sequence guards in one table (GUARDS), the checks of every
 * doStep (finite step size > 0, the expected communication point, the fixed step of a
 * fixed-step model, finite Real inputs), the parameter check at exitInitializationMode and
 * the status mapping. The model (fmu_model.h) supplies its variable table and its core.
 *
 * Statuses, and when each is returned (each function says which of them it can return):
 *   fmi2OK       the call did what it was asked;
 *   fmi2Discard  a doStep met numerical trouble (a non-finite Real input, or a non-finite
 *                value inside the step): the outputs keep the values of the last step, the
 *                instance is in the standard's stepFailed phase (get values, get/set FMU
 *                state, terminate, reset, free); a status that is not available;
 *   fmi2Error    a refusal: a call in a phase where the standard forbids it, a NULL
 *                argument the standard forbids, an unknown or wrongly typed value
 *                reference, a parameter out of range at exitInitializationMode (the
 *                instance is then in the error phase: get, reset, free), a step size that
 *                is not finite and > 0 or differs from the first of a fixed-step model, a
 *                communication point other than the previous one plus its step, an FMU
 *                state that does not fit, a function this FMU does not offer;
 *   fmi2Fatal    never (no failure here leaves the instance unusable).
 * Every status above fmi2OK comes with one log message through the host's logger (when it
 * gave one), safe for printf-style loggers (see fmu_log).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_instance.h"

/* Relative tolerance on the communication point, in units of the step (slave.py's
 * TIME_TOLERANCE), and on the step size of a fixed-step model (the controller core's). */
#define TIME_TOLERANCE 1e-6
#define STEP_TOLERANCE 1e-9

/* ---- helpers ------------------------------------------------------------------------ */

const char *fmu_resources(void *ctx) { return ((const FmuInstance *)ctx)->resources; }
double fmu_start_time(void *ctx) { return ((const FmuInstance *)ctx)->start_time; }

static int hex_digit(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* The path of a resource location: "file:///p" and "file://localhost/p" give "/p" (with
 * %XX decoded), "file:/p" gives "/p", anything else is taken as a path. NULL for NULL, an
 * empty text or no memory. */
static char *resource_path(const char *location) {
    const char *p = location;
    char *out, *o;
    if (location == NULL || location[0] == '\0') return NULL;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
    else return fmu_strdup(location);
    out = o = (char *)malloc(strlen(p) + 1);
    if (out == NULL) return NULL;
    for (; *p; ++p) {
        if (p[0] == '%' && hex_digit(p[1]) >= 0 && hex_digit(p[2]) >= 0) {
            *o++ = (char)(hex_digit(p[1]) * 16 + hex_digit(p[2]));
            p += 2;
        } else {
            *o++ = *p;
        }
    }
    *o = '\0';
    return out;
}

char *fmu_strdup(const char *text) {
    size_t n = strlen(text) + 1;
    char *copy = (char *)malloc(n);
    if (copy != NULL) memcpy(copy, text, n);
    return copy;
}

void fmu_log(const FmuInstance *inst, fmi2Status status, const char *fmt, ...) {
    static const char *const CATEGORY[] = {"logAll", "logStatusWarning", "logStatusDiscard",
                                           "logStatusError", "logStatusFatal", "logAll"};
    char text[FMU_MESSAGE_SIZE], safe[2 * FMU_MESSAGE_SIZE];
    size_t i, n = 0;
    va_list args;
    if (inst == NULL || inst->callbacks.logger == NULL) return;
    if (status == fmi2OK && !inst->logging_on) return;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    /* The text becomes the logger's format with every '%' doubled: a printf-style logger
     * prints it as it is and reads no argument; a logger that does not format (a ctypes
     * callback such as the project's master has) undoes the doubling, as for the Python
     * flavour (fmu_common/slave.py safe_log_text). */
    for (i = 0; text[i] != '\0'; ++i) {
        if (text[i] == '%') safe[n++] = '%';
        safe[n++] = text[i];
    }
    safe[n] = '\0';
    inst->callbacks.logger(inst->callbacks.componentEnvironment, inst->name, status,
                           CATEGORY[status <= fmi2Pending ? status : 0], safe);
}

void fmu_collect(void *ctx, const char *message) {
    FmuInstance *inst = (FmuInstance *)ctx;
    size_t used = strlen(inst->message);
    if (message == NULL || used + 2 >= sizeof inst->message) return;
    snprintf(inst->message + used, sizeof inst->message - used, "%s%s", used ? " " : "",
             message);
}

static const char *phase_name(FmuPhase phase) {
    switch (phase) {
    case PHASE_INSTANTIATED: return "instantiated";
    case PHASE_INITIALIZATION: return "initializationMode";
    case PHASE_STEPPING: return "stepComplete";
    case PHASE_STEP_FAILED: return "stepFailed (the last doStep was discarded)";
    case PHASE_TERMINATED: return "terminated";
    default: return "error (exitInitializationMode refused the parameters)";
    }
}

/* ---- the call-sequence guards: the phases in which each function may be called -------- */

enum { ANY_PHASE = PHASE_INSTANTIATED | PHASE_INITIALIZATION | PHASE_STEPPING |
                   PHASE_STEP_FAILED | PHASE_TERMINATED | PHASE_ERROR };

typedef enum {
    F_SET_DEBUG_LOGGING, F_SETUP_EXPERIMENT, F_ENTER_INIT, F_EXIT_INIT, F_TERMINATE, F_RESET,
    F_GET, F_SET, F_DO_STEP, F_FMU_STATE, F_STATUS, F_COUNT
} FmuFunction;

static const struct {
    const char *name;
    int phases;
} GUARDS[F_COUNT] = {
    {"fmi2SetDebugLogging", ANY_PHASE},
    {"fmi2SetupExperiment", PHASE_INSTANTIATED},
    {"fmi2EnterInitializationMode", PHASE_INSTANTIATED},
    {"fmi2ExitInitializationMode", PHASE_INITIALIZATION},
    {"fmi2Terminate", PHASE_STEPPING | PHASE_STEP_FAILED},
    {"fmi2Reset", ANY_PHASE},
    {"fmi2Get<Type>", PHASE_INITIALIZATION | PHASE_STEPPING | PHASE_STEP_FAILED |
                          PHASE_TERMINATED | PHASE_ERROR},
    {"fmi2Set<Type>", PHASE_INSTANTIATED | PHASE_INITIALIZATION | PHASE_STEPPING},
    {"fmi2DoStep", PHASE_STEPPING},
    {"fmi2<Get/Set/Free/Serialize>FMUstate", ANY_PHASE},
    {"fmi2Get<Type>Status", PHASE_STEPPING | PHASE_STEP_FAILED | PHASE_TERMINATED},
};

/* The instance c if function f may be called on it now; otherwise NULL, logged. */
static FmuInstance *guard(fmi2Component c, FmuFunction f) {
    FmuInstance *inst = (FmuInstance *)c;
    if (inst == NULL) return NULL;
    if (!(inst->phase & GUARDS[f].phases)) {
        fmu_log(inst, fmi2Error, "%s must not be called in phase %s.", GUARDS[f].name,
                phase_name(inst->phase));
        return NULL;
    }
    return inst;
}

/* ---- values ------------------------------------------------------------------------- */

static const char *type_name(FmuType type) {
    static const char *const NAMES[] = {"Real", "Integer", "Boolean", "String"};
    return NAMES[type];
}

void fmu_free_values(FmuValue *values) {
    size_t i;
    if (values == NULL) return;
    for (i = 0; i < FMU_MODEL.n_variables; ++i) free(values[i].string);
    free(values);
}

static void free_values(FmuInstance *inst) {
    fmu_free_values(inst->values);
    inst->values = NULL;
}

/* Every variable at its start value; 0 on success, -1 for no memory (values left NULL). */
static int start_values(FmuInstance *inst) {
    size_t i;
    inst->values = (FmuValue *)calloc(FMU_MODEL.n_variables, sizeof(FmuValue));
    if (inst->values == NULL) return -1;
    for (i = 0; i < FMU_MODEL.n_variables; ++i) {
        const FmuVariable *v = &FMU_MODEL.variables[i];
        inst->values[i].real = v->start_real;
        inst->values[i].integer = v->start_integer;
        inst->values[i].string = fmu_strdup(v->start_string ? v->start_string : "");
        if (inst->values[i].string == NULL) {
            free_values(inst);
            return -1;
        }
    }
    return 0;
}

/* 0 if every vr names a variable of the type that may be read (set = 0) or written
 * (set = 1) now; otherwise -1, logged. */
static int check_references(const FmuInstance *inst, const char *function,
                            const fmi2ValueReference vr[], size_t nvr, const void *values,
                            FmuType type, int set) {
    size_t i;
    if (nvr > 0 && (vr == NULL || values == NULL)) {
        fmu_log(inst, fmi2Error, "%s: the value reference or value array is NULL.", function);
        return -1;
    }
    for (i = 0; i < nvr; ++i) {
        const FmuVariable *v;
        if (vr[i] >= FMU_MODEL.n_variables) {
            fmu_log(inst, fmi2Error, "%s: value reference %u is not a variable of %s.",
                    function, vr[i], FMU_MODEL.identifier);
            return -1;
        }
        v = &FMU_MODEL.variables[vr[i]];
        if (v->type != type) {
            fmu_log(inst, fmi2Error, "%s: value reference %u (%s) is a %s, not a %s.",
                    function, vr[i], v->name, type_name(v->type), type_name(type));
            return -1;
        }
        if (set && v->causality == FMU_OUTPUT) {
            fmu_log(inst, fmi2Error, "%s: %s (value reference %u) is an output; it cannot "
                    "be set.", function, v->name, vr[i]);
            return -1;
        }
        if (set && v->causality == FMU_PARAMETER && inst->phase == PHASE_STEPPING) {
            fmu_log(inst, fmi2Error, "%s: %s (value reference %u) is a fixed parameter; it "
                    "can be set only before fmi2ExitInitializationMode.", function, v->name,
                    vr[i]);
            return -1;
        }
    }
    return 0;
}

/* 1 if every vr is a variable whose inst->real_access has the bit `access` (and the
 * arrays are not NULL): fmi2SetReal's check in one table look-up per reference (no
 * walk through the variable table); 0 otherwise, and check_references then says which
 * reference is wrong. */
static int real_references(const FmuInstance *inst, const fmi2ValueReference vr[],
                           size_t nvr, const void *values, unsigned access) {
    const unsigned char *allowed = inst->real_access;
    const size_t n = FMU_MODEL.n_variables;
    size_t i;
    if (nvr > 0 && (vr == NULL || values == NULL)) return 0;
    for (i = 0; i < nvr; ++i)
        if (vr[i] >= n || !(allowed[vr[i]] & access)) return 0;
    return 1;
}

#define GET_VALUES(FIELD, TYPE, CAST)                                                    \
    size_t i;                                                                            \
    FmuInstance *inst = guard(c, F_GET);                                                 \
    if (inst == NULL) return fmi2Error;                                                  \
    if (check_references(inst, GUARDS[F_GET].name, vr, nvr, value, TYPE, 0)) return fmi2Error; \
    for (i = 0; i < nvr; ++i) value[i] = CAST inst->values[vr[i]].FIELD;                 \
    return fmi2OK

#define SET_VALUES(FIELD, TYPE, CAST)                                                    \
    size_t i;                                                                            \
    FmuInstance *inst = guard(c, F_SET);                                                 \
    if (inst == NULL) return fmi2Error;                                                  \
    if (check_references(inst, GUARDS[F_SET].name, vr, nvr, value, TYPE, 1)) return fmi2Error; \
    for (i = 0; i < nvr; ++i) inst->values[vr[i]].FIELD = CAST value[i];                \
    return fmi2OK

/* 1 if vr[i] = vr[0] + i for every i < nvr (nvr >= 1), tested in fours */
static int consecutive(const fmi2ValueReference vr[], size_t nvr) {
    const fmi2ValueReference r0 = vr[0];
    fmi2ValueReference off = 0, i;
    const fmi2ValueReference n = (fmi2ValueReference)nvr;
    for (i = 0; i + 3 < n; i += 4)
        off |= (vr[i] - (r0 + i)) | (vr[i + 1] - (r0 + i + 1)) | (vr[i + 2] - (r0 + i + 2)) |
               (vr[i + 3] - (r0 + i + 3));
    for (; i < n; ++i) off |= vr[i] - (r0 + i);
    return off == 0 && (size_t)n == nvr;
}

/* fmi2Get<Type>: fmi2OK; fmi2Error for a phase before initialization mode, a NULL array,
 * an unknown value reference or one of another type. fmi2GetReal checks and copies in one
 * pass over vr with one look-up in inst->real_access each, so on fmi2Error some of value[]
 * may have been written (FMI 2.0 leaves them undefined then). */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    const unsigned char *allowed;
    const FmuValue *values;
    size_t i;
    FmuInstance *inst = guard(c, F_GET);
    if (inst == NULL) return fmi2Error;
    allowed = inst->real_access;
    values = inst->values;
    if (nvr > 0 && (vr == NULL || value == NULL)) i = 0;
    else if (nvr >= 4 && vr[0] < FMU_MODEL.n_variables && nvr <= inst->real_run[vr[0]] &&
             consecutive(vr, nvr)) { /* the usual call: a run of Reals, no look-ups */
        values += vr[0];
        for (i = 0; i + 3 < nvr; i += 4) {
            value[i] = values[i].real;
            value[i + 1] = values[i + 1].real;
            value[i + 2] = values[i + 2].real;
            value[i + 3] = values[i + 3].real;
        }
        for (; i < nvr; ++i) value[i] = values[i].real;
    } else
        for (i = 0; i < nvr; ++i) { /* the check and the copy in one pass */
            const fmi2ValueReference r = vr[i];
            if (r >= FMU_MODEL.n_variables || !(allowed[r] & FMU_REAL_GET)) break;
            value[i] = values[r].real;
        }
    if (i == nvr) return fmi2OK;
    /* a bad reference or array: check_references says which (value[] may be written) */
    if (check_references(inst, GUARDS[F_GET].name, vr, nvr, value, FMU_REAL, 0))
        return fmi2Error;
    for (i = 0; i < nvr; ++i) value[i] = values[vr[i]].real;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) { GET_VALUES(integer, FMU_INTEGER, ); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) { GET_VALUES(integer, FMU_BOOLEAN, ); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) { GET_VALUES(string, FMU_STRING, (fmi2String)); }

/* fmi2Set<Type>: fmi2OK (nothing set unless every reference is good); fmi2Error for a phase
 * after stepping, a NULL array, an unknown reference, one of another type, an output, or a
 * parameter after initialization. A non-finite Real is stored: doStep discards it. */
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    size_t i;
    FmuInstance *inst = guard(c, F_SET);
    if (inst == NULL) return fmi2Error;
    if (!real_references(inst, vr, nvr, value, inst->phase == PHASE_STEPPING
                                                   ? FMU_REAL_SET_STEPPING : FMU_REAL_SET)) {
        if (check_references(inst, GUARDS[F_SET].name, vr, nvr, value, FMU_REAL, 1))
            return fmi2Error;
    }
    for (i = 0; i < nvr; ++i) inst->values[vr[i]].real = value[i];
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) { SET_VALUES(integer, FMU_INTEGER, ); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    SET_VALUES(integer, FMU_BOOLEAN, (fmi2Boolean) !!);
}

/* fmi2SetString: as the other setters; also fmi2Error for a NULL string or no memory. */
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    size_t i;
    FmuInstance *inst = guard(c, F_SET);
    if (inst == NULL) return fmi2Error;
    if (check_references(inst, GUARDS[F_SET].name, vr, nvr, value, FMU_STRING, 1))
        return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        char *copy = value[i] ? fmu_strdup(value[i]) : NULL;
        if (copy == NULL) {
            fmu_log(inst, fmi2Error, "fmi2SetString: %s for %s.",
                    value[i] ? "no memory" : "a NULL string",
                    FMU_MODEL.variables[vr[i]].name);
            return fmi2Error;
        }
        free(inst->values[vr[i]].string);
        inst->values[vr[i]].string = copy;
    }
    return fmi2OK;
}

/* ---- life cycle ---------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

/* fmi2Instantiate: the instance, or NULL (logged when there is a logger) for a NULL or
 * empty instance name, a type other than co-simulation, a GUID of another FMU, no memory.
 * NULL callbacks, or a NULL logger or allocator in them, are allowed (no messages; the
 * FMU's own memory functions are used in any case: canNotUseMemoryManagementFunctions). */
fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    FmuInstance probe, *inst;
    size_t i;
    (void)visible;
    memset(&probe, 0, sizeof probe);
    if (functions != NULL) probe.callbacks = *functions;
    probe.name = (char *)(instanceName ? instanceName : "");
    if (instanceName == NULL || instanceName[0] == '\0') {
        fmu_log(&probe, fmi2Error, "fmi2Instantiate: the instance name is NULL or empty.");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        fmu_log(&probe, fmi2Error, "fmi2Instantiate: %s is a co-simulation FMU only.",
                FMU_MODEL.identifier);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, FMU_MODEL.guid) != 0) {
        fmu_log(&probe, fmi2Error, "fmi2Instantiate: GUID %s is not that of this %s binary "
                "(%s).", fmuGUID ? fmuGUID : "(NULL)", FMU_MODEL.identifier, FMU_MODEL.guid);
        return NULL;
    }
    inst = (FmuInstance *)calloc(1, sizeof(FmuInstance));
    if (inst == NULL) return NULL;
    *inst = probe;
    inst->logging_on = loggingOn != fmi2False;
    inst->phase = PHASE_INSTANTIATED;
    inst->name = fmu_strdup(instanceName);
    inst->resources = resource_path(fmuResourceLocation);
    inst->real_inputs = (size_t *)calloc(FMU_MODEL.n_variables + 1, sizeof(size_t));
    inst->real_access = (unsigned char *)calloc(FMU_MODEL.n_variables + 1, 1);
    inst->real_run = (size_t *)calloc(FMU_MODEL.n_variables + 1, sizeof(size_t));
    if (inst->name == NULL || inst->real_inputs == NULL || inst->real_access == NULL ||
        inst->real_run == NULL || start_values(inst) != 0) {
        fmu_log(&probe, fmi2Error, "fmi2Instantiate: no memory.");
        free(inst->real_run);
        free(inst->real_access);
        free(inst->real_inputs);
        free(inst->resources);
        free(inst->name);
        free(inst);
        return NULL;
    }
    for (i = 0; i < FMU_MODEL.n_variables; ++i) {
        const FmuVariable *v = &FMU_MODEL.variables[i];
        if (v->type != FMU_REAL) continue;
        inst->real_access[i] = FMU_REAL_GET;
        if (v->causality != FMU_OUTPUT) inst->real_access[i] |= FMU_REAL_SET;
        if (v->causality == FMU_INPUT) {
            inst->real_access[i] |= FMU_REAL_SET_STEPPING;
            inst->real_inputs[inst->n_real_inputs++] = i;
        }
    }
    for (i = FMU_MODEL.n_variables; i-- > 0;) /* the Reals from i on, without a gap */
        inst->real_run[i] = inst->real_access[i] ? inst->real_run[i + 1] + 1 : 0;
    return inst;
}

static void drop_core(FmuInstance *inst) {
    if (inst->core != NULL) FMU_MODEL.destroy(inst->core);
    inst->core = NULL;
}

/* fmi2FreeInstance: releases everything; NULL is allowed (nothing happens). */
void fmi2FreeInstance(fmi2Component c) {
    FmuInstance *inst = (FmuInstance *)c;
    if (inst == NULL) return;
    drop_core(inst);
    free_values(inst);
    free(inst->real_run);
    free(inst->real_access);
    free(inst->real_inputs);
    free(inst->resources);
    free(inst->name);
    free(inst);
}

/* fmi2SetDebugLogging: fmi2OK (the categories are not filtered); fmi2Error for NULL c. */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    FmuInstance *inst = guard(c, F_SET_DEBUG_LOGGING);
    (void)nCategories;
    (void)categories;
    if (inst == NULL) return fmi2Error;
    inst->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

/* fmi2SetupExperiment: fmi2OK; fmi2Error outside the instantiated phase or for a start
 * time that is not finite. Tolerance and stop time are not used. */
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    FmuInstance *inst = guard(c, F_SETUP_EXPERIMENT);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (inst == NULL) return fmi2Error;
    if (!fmu_is_finite(startTime)) {
        fmu_log(inst, fmi2Error, "fmi2SetupExperiment: the start time is not finite.");
        return fmi2Error;
    }
    inst->start_time = startTime;
    return fmi2OK;
}

/* fmi2EnterInitializationMode: fmi2OK; fmi2Error outside the instantiated phase. */
fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    FmuInstance *inst = guard(c, F_ENTER_INIT);
    if (inst == NULL) return fmi2Error;
    inst->phase = PHASE_INITIALIZATION;
    return fmi2OK;
}

/* Copy the Real inputs into the core if all are finite; 0, or -1 (nothing copied). */
static int copy_inputs(FmuInstance *inst) {
    size_t i;
    for (i = 0; i < inst->n_real_inputs; ++i)
        if (!fmu_is_finite(inst->values[inst->real_inputs[i]].real)) return -1;
    FMU_MODEL.set_inputs(inst->core, inst->values);
    return 0;
}

/* The number of parameters outside the range their Variable declares (the model
 * description's min and max), each reported as fmu_common/slave.py's range_problem words
 * it. NaN lies in every range here: the model's check refuses it. */
static int check_ranges(FmuInstance *inst) {
    char value[32], low[32], high[32], bound[80], text[256];
    size_t i;
    int problems = 0;
    for (i = 0; i < FMU_MODEL.n_variables; ++i) {
        const FmuVariable *v = &FMU_MODEL.variables[i];
        const double x = v->type == FMU_REAL ? inst->values[i].real
                                             : (double)inst->values[i].integer;
        const char *space = v->unit[0] ? " " : "";
        if (v->causality != FMU_PARAMETER || (v->type != FMU_REAL && v->type != FMU_INTEGER) ||
            !(x < v->min || x > v->max))
            continue;
        if (v->type == FMU_REAL) fmu_format_real(value, sizeof value, x);
        else snprintf(value, sizeof value, "%d", inst->values[i].integer);
        snprintf(low, sizeof low, "%g", v->min);
        snprintf(high, sizeof high, "%g", v->max);
        if (v->max == HUGE_VAL) snprintf(bound, sizeof bound, ">= %s", low);
        else if (v->min == -HUGE_VAL) snprintf(bound, sizeof bound, "<= %s", high);
        else snprintf(bound, sizeof bound, "in [%s, %s]", low, high);
        snprintf(text, sizeof text, "%s = %s%s%s is out of range: it must be %s%s%s.", v->name,
                 value, space, v->unit, bound, space, v->unit);
        fmu_collect(inst, text);
        ++problems;
    }
    return problems;
}

/* fmi2ExitInitializationMode: fmi2OK, the core built from the parameters and the outputs
 * set; fmi2Error outside initialization mode, or for parameters out of the range of their
 * Variable or refused by the model's check (one message naming each parameter, its value
 * and its range; the instance is then in the error phase), or for no memory. */
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    int problems;
    FmuInstance *inst = guard(c, F_EXIT_INIT);
    if (inst == NULL) return fmi2Error;
    inst->message[0] = '\0';
    /* the declared ranges, then the model's check: every problem in one message */
    problems = FMU_MODEL.checks_declared_ranges ? 0 : check_ranges(inst);
    if (FMU_MODEL.check(inst->values, fmu_collect, inst) == 0 && problems == 0)
        inst->core = FMU_MODEL.create(inst->values, fmu_collect, inst);
    if (inst->core == NULL) {
        fmu_log(inst, fmi2Error, "fmi2ExitInitializationMode refused the parameters of %s: %s",
                FMU_MODEL.identifier, inst->message[0] ? inst->message : "no memory.");
        inst->phase = PHASE_ERROR;
        return fmi2Error;
    }
    copy_inputs(inst); /* non-finite inputs are left out here and discarded by doStep */
    FMU_MODEL.get_outputs(inst->core, inst->values);
    inst->phase = PHASE_STEPPING;
    inst->expected_time = inst->last_successful = inst->start_time;
    inst->first_step = 0.0;
    return fmi2OK;
}

/* fmi2Terminate: fmi2OK; fmi2Error before initialization or when already terminated. */
fmi2Status fmi2Terminate(fmi2Component c) {
    FmuInstance *inst = guard(c, F_TERMINATE);
    if (inst == NULL) return fmi2Error;
    inst->phase = PHASE_TERMINATED;
    return fmi2OK;
}

/* fmi2Reset: fmi2OK, the instance as instantiated (every variable at its start value);
 * fmi2Error for NULL c or no memory (the instance is then in the error phase). */
fmi2Status fmi2Reset(fmi2Component c) {
    FmuInstance *inst = guard(c, F_RESET);
    if (inst == NULL) return fmi2Error;
    drop_core(inst);
    free_values(inst);
    inst->start_time = inst->expected_time = inst->first_step = inst->last_successful = 0.0;
    if (start_values(inst) != 0) {
        inst->phase = PHASE_ERROR;
        fmu_log(inst, fmi2Error, "fmi2Reset: no memory.");
        return fmi2Error;
    }
    inst->phase = PHASE_INSTANTIATED;
    return fmi2OK;
}

/* ---- stepping ------------------------------------------------------------------------ */

static double distance(double a, double b) { return a > b ? a - b : b - a; }

/* fmi2DoStep: fmi2OK, the outputs those at currentCommunicationPoint + h; fmi2Discard for
 * a non-finite Real input or a non-finite value in the step (outputs held, phase
 * stepFailed); fmi2Error outside stepComplete, for h not finite and > 0, a communication
 * point other than the previous one plus its step, a step other than the first of a
 * fixed-step model, or a step the core refuses (nothing changed). */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    char a[32], b[32];
    int status;
    FmuInstance *inst = guard(c, F_DO_STEP);
    (void)noSetPrior;
    if (inst == NULL) return fmi2Error;
    if (!(h > 0.0 && fmu_is_finite(h))) {
        fmu_format_real(a, sizeof a, h);
        fmu_log(inst, fmi2Error, "fmi2DoStep: the step size must be a finite number > 0 s, "
                "got %s.", a);
        return fmi2Error;
    }
    if (!(distance(t, inst->expected_time) <= TIME_TOLERANCE * h)) {
        fmu_format_real(a, sizeof a, t);
        fmu_format_real(b, sizeof b, inst->expected_time);
        fmu_log(inst, fmi2Error, "fmi2DoStep at communication point %s s, expected %s s (the "
                "previous point plus its step).", a, b);
        return fmi2Error;
    }
    if (!FMU_MODEL.variable_step && inst->first_step > 0.0 &&
        distance(h, inst->first_step) > STEP_TOLERANCE * inst->first_step) {
        fmu_format_real(a, sizeof a, h);
        fmu_format_real(b, sizeof b, inst->first_step);
        fmu_log(inst, fmi2Error, "fmi2DoStep: %s takes a fixed step; got %s s after %s s.",
                FMU_MODEL.identifier, a, b);
        return fmi2Error;
    }
    if (copy_inputs(inst) != 0) {
        size_t i;
        size_t used = 0;
        inst->message[0] = '\0';
        for (i = 0; i < inst->n_real_inputs; ++i) {
            const size_t vr = inst->real_inputs[i];
            if (fmu_is_finite(inst->values[vr].real) || used + 96 > sizeof inst->message) continue;
            fmu_format_real(a, sizeof a, inst->values[vr].real);
            used += (size_t)snprintf(inst->message + used, sizeof inst->message - used, "%s%s = %s",
                                     used ? ", " : "", FMU_MODEL.variables[vr].name, a);
        }
        fmu_format_real(a, sizeof a, t);
        fmu_log(inst, fmi2Discard, "fmi2DoStep at t = %s s: a non-finite input (%s); the step "
                "is discarded and the outputs held.", a, inst->message);
        inst->phase = PHASE_STEP_FAILED;
        return fmi2Discard;
    }
    inst->message[0] = '\0';
    status = FMU_MODEL.step(inst->core, t, h, fmu_collect, inst);
    if (status != FMU_MODEL_OK) {
        fmu_format_real(a, sizeof a, t);
        fmu_log(inst, status == FMU_MODEL_DISCARD ? fmi2Discard : fmi2Error,
                "fmi2DoStep at t = %s s: %s", a, inst->message);
        if (status == FMU_MODEL_DISCARD) inst->phase = PHASE_STEP_FAILED;
        return status == FMU_MODEL_DISCARD ? fmi2Discard : fmi2Error;
    }
    FMU_MODEL.get_outputs(inst->core, inst->values);
    if (inst->first_step == 0.0) inst->first_step = h;
    inst->expected_time = t + h;
    inst->last_successful = t + h;
    return fmi2OK;
}

/* fmi2CancelStep: fmi2Error (doStep never runs asynchronously). */
fmi2Status fmi2CancelStep(fmi2Component c) {
    fmu_log((FmuInstance *)c, fmi2Error, "fmi2CancelStep: doStep never runs asynchronously.");
    return fmi2Error;
}

/* fmi2SetRealInputDerivatives, fmi2GetRealOutputDerivatives: fmi2Error (not offered:
 * canInterpolateInputs is false, maxOutputDerivativeOrder 0). */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    fmu_log((FmuInstance *)c, fmi2Error, "fmi2SetRealInputDerivatives is not offered.");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    fmu_log((FmuInstance *)c, fmi2Error, "fmi2GetRealOutputDerivatives is not offered.");
    return fmi2Error;
}

/* fmi2GetDirectionalDerivative: fmi2Error (providesDirectionalDerivative is false). */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                        size_t nUnknown, const fmi2ValueReference vKnown[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown, (void)nUnknown, (void)vKnown, (void)nKnown, (void)dvKnown;
    (void)dvUnknown;
    fmu_log((FmuInstance *)c, fmi2Error, "fmi2GetDirectionalDerivative is not offered.");
    return fmi2Error;
}

/* fmi2Get<Type>Status: fmi2OK for fmi2LastSuccessfulTime (Real) and fmi2Terminated
 * (Boolean, always false: the FMU never asks to stop); fmi2Discard for every other kind
 * (not available: no asynchronous step); fmi2Error before stepping or for a NULL value. */
static fmi2Status status_query(fmi2Component c, const void *value) {
    FmuInstance *inst = guard(c, F_STATUS);
    if (inst == NULL) return fmi2Error;
    if (value == NULL) {
        fmu_log(inst, fmi2Error, "fmi2Get<Type>Status: the value pointer is NULL.");
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    return status_query(c, value) == fmi2OK ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    fmi2Status status = status_query(c, value);
    if (status != fmi2OK) return status;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = ((FmuInstance *)c)->last_successful;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    return status_query(c, value) == fmi2OK ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    fmi2Status status = status_query(c, value);
    if (status != fmi2OK) return status;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    return status_query(c, value) == fmi2OK ? fmi2Discard : fmi2Error;
}

FmuInstance *fmu_state_guard(fmi2Component c) { return guard(c, F_FMU_STATE); }
