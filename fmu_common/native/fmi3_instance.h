/*
 * fmi3_instance.h - the FMI 3.0 instance of the native FMUs, between fmi3_cs.c (the
 * translation to the shared FMI 2.0 layer) and fmi3_unoffered.c (what is not offered).
 */
#ifndef FTSC_FMI3_INSTANCE_H
#define FTSC_FMI3_INSTANCE_H

/* The standard's fmi3FunctionTypes.h declares two callbacks as "()": C99, but clang's
 * -Wstrict-prototypes (zig cc) warns about it; the warning is silenced for that header only. */
#if defined(__clang__)
#pragma clang diagnostic push
#pragma clang diagnostic ignored "-Wstrict-prototypes"
#endif
#include "fmi3Functions.h"
#if defined(__clang__)
#pragma clang diagnostic pop
#endif
#include "fmu_instance.h"

typedef struct {
    fmi2Component c2; /* the layer's instance (an FmuInstance) */
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    fmi2CallbackFunctions callbacks; /* the layer's logger is relay(), with this struct */
} Instance3;

/* The layer's instance of an FMI 3.0 instance (NULL for NULL). */
FMU_INTERNAL FmuInstance *fmu3_layer(fmi3Instance instance);
/* A function these FMUs do not offer: fmi3Error, logged. */
FMU_INTERNAL fmi3Status fmu3_refuse(fmi3Instance instance, const char *function);

#endif /* FTSC_FMI3_INSTANCE_H */
