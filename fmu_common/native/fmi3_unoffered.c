/*
 * fmi3_unoffered.c - the FMI 3.0 functions the native FMUs do not offer (co-simulation
 * without event mode, clocks, configuration mode, derivatives; no variable of the other
 * integer types, Float32 or Binary; no model exchange or scheduled execution): each
 * returns fmi3Error with one message through the host's logger.
 */
#include "fmi3_instance.h"

/* The value types these FMUs have no variable of. */
#define NO_SUCH_TYPE(NAME, T, CONST)                                                          \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,       \
                    CONST T values[], size_t nValues) {                                     \
        (void)vr, (void)nvr, (void)values, (void)nValues;                                   \
        return fmu3_refuse(instance, #NAME);                                                     \
    }

NO_SUCH_TYPE(fmi3GetFloat32, fmi3Float32, )
NO_SUCH_TYPE(fmi3GetInt8, fmi3Int8, )
NO_SUCH_TYPE(fmi3GetUInt8, fmi3UInt8, )
NO_SUCH_TYPE(fmi3GetInt16, fmi3Int16, )
NO_SUCH_TYPE(fmi3GetUInt16, fmi3UInt16, )
NO_SUCH_TYPE(fmi3GetUInt32, fmi3UInt32, )
NO_SUCH_TYPE(fmi3GetInt64, fmi3Int64, )
NO_SUCH_TYPE(fmi3GetUInt64, fmi3UInt64, )
NO_SUCH_TYPE(fmi3SetFloat32, fmi3Float32, const)
NO_SUCH_TYPE(fmi3SetInt8, fmi3Int8, const)
NO_SUCH_TYPE(fmi3SetUInt8, fmi3UInt8, const)
NO_SUCH_TYPE(fmi3SetInt16, fmi3Int16, const)
NO_SUCH_TYPE(fmi3SetUInt16, fmi3UInt16, const)
NO_SUCH_TYPE(fmi3SetUInt32, fmi3UInt32, const)
NO_SUCH_TYPE(fmi3SetInt64, fmi3Int64, const)
NO_SUCH_TYPE(fmi3SetUInt64, fmi3UInt64, const)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)vr, (void)nvr, (void)valueSizes, (void)values, (void)nValues;
    return fmu3_refuse(instance, "fmi3GetBinary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)vr, (void)nvr, (void)valueSizes, (void)values, (void)nValues;
    return fmu3_refuse(instance, "fmi3SetBinary");
}

/* ---- what these FMUs do not offer -------------------------------------------------------- */

#define NOT_OFFERED_1(NAME)                                                                   \
    fmi3Status NAME(fmi3Instance instance) { return fmu3_refuse(instance, #NAME); }

NOT_OFFERED_1(fmi3EnterEventMode)
NOT_OFFERED_1(fmi3EnterConfigurationMode)
NOT_OFFERED_1(fmi3ExitConfigurationMode)
NOT_OFFERED_1(fmi3EvaluateDiscreteStates)
NOT_OFFERED_1(fmi3EnterContinuousTimeMode)
NOT_OFFERED_1(fmi3EnterStepMode)

/* Functions over value references and one array (clocks, intervals, shifts). */
#define NOT_OFFERED_VR(NAME, T, CONST)                                                        \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,       \
                    CONST T values[]) {                                                     \
        (void)vr, (void)nvr, (void)values;                                                  \
        return fmu3_refuse(instance, #NAME);                                                     \
    }

NOT_OFFERED_VR(fmi3GetClock, fmi3Clock, )
NOT_OFFERED_VR(fmi3SetClock, fmi3Clock, const)
NOT_OFFERED_VR(fmi3GetShiftDecimal, fmi3Float64, )
NOT_OFFERED_VR(fmi3SetIntervalDecimal, fmi3Float64, const)
NOT_OFFERED_VR(fmi3SetShiftDecimal, fmi3Float64, const)

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    return fmu3_refuse(instance, "fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    return fmu3_refuse(instance, "fmi3GetIntervalFraction");
}

/* Functions over value references, counters and resolutions. */
#define NOT_OFFERED_FRACTION(NAME, CONST)                                                     \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,       \
                    CONST fmi3UInt64 counters[], CONST fmi3UInt64 resolutions[]) {          \
        (void)vr, (void)nvr, (void)counters, (void)resolutions;                             \
        return fmu3_refuse(instance, #NAME);                                                     \
    }

NOT_OFFERED_FRACTION(fmi3GetShiftFraction, )
NOT_OFFERED_FRACTION(fmi3SetIntervalFraction, const)
NOT_OFFERED_FRACTION(fmi3SetShiftFraction, const)

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    return fmu3_refuse(instance, "fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents;
    (void)elementIndicesOfIndependents, (void)dependencyKinds, (void)nDependencies;
    return fmu3_refuse(instance, "fmi3GetVariableDependencies");
}

/* The directional and the adjoint derivative have one signature. */
#define NOT_OFFERED_DERIVATIVE(NAME)                                                          \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference unknowns[],             \
                    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,    \
                    const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],      \
                    size_t nSensitivity) {                                                  \
        (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed;           \
        (void)nSeed, (void)sensitivity, (void)nSensitivity;                                 \
        return fmu3_refuse(instance, #NAME);                                                     \
    }

NOT_OFFERED_DERIVATIVE(fmi3GetDirectionalDerivative)
NOT_OFFERED_DERIVATIVE(fmi3GetAdjointDerivative)

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged, (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined, (void)nextEventTime;
    return fmu3_refuse(instance, "fmi3UpdateDiscreteStates");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return fmu3_refuse(instance, "fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return fmu3_refuse(instance, "fmi3SetTime");
}

/* Model-exchange functions over one array of Float64. */
#define NOT_OFFERED_ME(NAME, CONST)                                                           \
    fmi3Status NAME(fmi3Instance instance, CONST fmi3Float64 values[], size_t n) {          \
        (void)values, (void)n;                                                              \
        return fmu3_refuse(instance, #NAME);                                                     \
    }

NOT_OFFERED_ME(fmi3SetContinuousStates, const)
NOT_OFFERED_ME(fmi3GetContinuousStateDerivatives, )
NOT_OFFERED_ME(fmi3GetEventIndicators, )
NOT_OFFERED_ME(fmi3GetContinuousStates, )
NOT_OFFERED_ME(fmi3GetNominalsOfContinuousStates, )

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return fmu3_refuse(instance, "fmi3GetNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return fmu3_refuse(instance, "fmi3GetNumberOfContinuousStates");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    return fmu3_refuse(instance, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    return fmu3_refuse(instance, "fmi3ActivateModelPartition");
}
