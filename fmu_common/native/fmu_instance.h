/*
 * fmu_instance.h - the instance of the shared FMI 2.0 co-simulation layer, between its two
 * files: fmi2_cs.c (the FMI functions, the guards, the steps) and fmu_state.c (the FMU
 * state and its serialized form).
 */
#ifndef FTSC_FMU_INSTANCE_H
#define FTSC_FMU_INSTANCE_H

#include "fmi2Functions.h"
#include "fmu_model.h"

/* Phases of the FMI 2.0 co-simulation state machine, as bits so that each function's
 * allowed phases are one mask (fmi2_cs.c, table GUARDS). */
typedef enum {
    PHASE_INSTANTIATED = 1,
    PHASE_INITIALIZATION = 2,
    PHASE_STEPPING = 4,    /* the standard's stepComplete */
    PHASE_STEP_FAILED = 8, /* after a doStep that returned fmi2Discard */
    PHASE_TERMINATED = 16,
    PHASE_ERROR = 32       /* after a refused exitInitializationMode */
} FmuPhase;

/* The bits of FmuInstance.real_access: a Real; a Real that may be set before stepping (not
 * an output); a Real that may be set while stepping (an input). */
enum { FMU_REAL_GET = 1, FMU_REAL_SET = 2, FMU_REAL_SET_STEPPING = 4 };

/* Longest log message passed to the host (the Python flavour's MAX_LOG_MESSAGE and some). */
#define FMU_MESSAGE_SIZE 4096

typedef struct FmuInstance {
    char *name;
    char *resources;  /* the resources folder as a path, or NULL (none given) */
    fmi2CallbackFunctions callbacks; /* a copy; any member may be NULL */
    int logging_on;
    FmuPhase phase;
    FmuValue *values; /* one per variable, by value reference */
    void *core;       /* NULL until exitInitializationMode */
    double start_time;
    double expected_time;   /* communication point the next doStep must start at */
    double first_step;      /* 0 until the first doStep */
    double last_successful; /* end of the last step taken */
    size_t *real_inputs;    /* value references of the Real inputs */
    size_t n_real_inputs;
    /* By value reference: FMU_REAL_GET, _SET, _SET_STEPPING, what fmi2GetReal and
     * fmi2SetReal may do with the variable (fmi2_cs.c's lookup-free fast path). */
    unsigned char *real_access;
    size_t *real_run; /* by value reference: how many Reals follow from it without a gap */
    char message[FMU_MESSAGE_SIZE]; /* reports of the model joined into one message */
} FmuInstance;

/* Log text with a status through the host's logger (if any), safe for printf ('%' doubled). */
FMU_INTERNAL void fmu_log(const FmuInstance *inst, fmi2Status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* The FmuReport the layer gives to the model: appends to inst->message. */
FMU_INTERNAL void fmu_collect(void *inst, const char *message);
/* A copy of text (NULL for no memory). */
FMU_INTERNAL char *fmu_strdup(const char *text);
/* The instance c if the FMU-state functions may be called on it now, else NULL (logged). */
FMU_INTERNAL FmuInstance *fmu_state_guard(fmi2Component c);
/* Release what the values array owns, and the array. */
FMU_INTERNAL void fmu_free_values(FmuValue *values);

#endif /* FTSC_FMU_INSTANCE_H */
