/* flexarm C runtime: the FMI 3.0 functions of an arm's FMU over flexarm_fmu.c's core. Every
   function of the standard is defined (an importer may look up all of them); those of the other
   kinds, of the variable types the FMU has none of, and of capabilities the model description
   does not claim (FMU state, derivatives, clocks, configuration) return fmi3Error with a
   message in words. The instance is allocated once, at instantiation (FMI 3.0 has no memory
   callbacks); nothing else allocates. */
#include <stdlib.h>

#include "fmi3Functions.h"

typedef struct {
    fmu_instance core;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} fmi3_instance;

static void fmi3_log(void *wrapper, int status, const char *category, const char *message)
{
    fmi3_instance *w = (fmi3_instance *)wrapper;
    if (w->log_message) {
        w->log_message(w->environment, (fmi3Status)status, category, message);
    }
}

static fmi3Status fmi3_status(int status)
{
    return status == FMU_OK ? fmi3OK : status == FMU_DISCARD ? fmi3Discard : fmi3Error;
}

#define FMI3_CORE(c) (&((fmi3_instance *)(c))->core)

static fmi3Status fmi3_unsupported(fmi3Instance c, const char *function, const char *why)
{
    char message[256];
    if (!c) {
        return fmi3Error;
    }
    snprintf(message, sizeof message, "%s is not supported: %s", function, why);
    fmu_error(FMI3_CORE(c), message);
    return fmi3Error;
}

/* Typed getters and setters of a type the FMU has no variable of: only an empty call is valid. */
static fmi3Status fmi3_no_variables(fmi3Instance c, const char *function, size_t nvr)
{
    char message[256];
    if (!c) {
        return fmi3Error;
    }
    if (nvr == 0) {
        return fmi3OK;
    }
    snprintf(message, sizeof message, "%s: this FMU has only Float64 variables", function);
    fmu_error(FMI3_CORE(c), message);
    return fmi3Error;
}

const char *fmi3GetVersion(void)
{
    return fmi3Version;
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    (void)nCategories;
    (void)categories;
    if (!instance) {
        return fmi3Error;
    }
    FMI3_CORE(instance)->logging = loggingOn != fmi3False;
    return fmi3OK;
}

static fmi3Instance fmi3_instantiate(const char *function, int cs, fmi3String instanceName,
                                     fmi3String instantiationToken, fmi3Boolean loggingOn,
                                     fmi3InstanceEnvironment instanceEnvironment,
                                     fmi3LogMessageCallback logMessage)
{
    fmi3_instance *w;
    const char *problem = 0;
    char message[256];
    if (cs != FMU_CS) {
        problem = FMU_CS ? "this FMU is for Co-Simulation only (the closed loop of a scenario)"
                         : "this FMU is for Model Exchange only (the plant)";
    } else if (!instantiationToken || strcmp(instantiationToken, FMU_INSTANTIATION_TOKEN) != 0) {
        problem = "the instantiation token is not this FMU's: its modelDescription.xml and binary "
                  "do not match";
    } else if (!instanceName || !instanceName[0]) {
        problem = "the instance has no name";
    }
    if (problem) {
        if (logMessage) {
            snprintf(message, sizeof message, "%s: %s", function, problem);
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", message);
        }
        return NULL;
    }
    w = (fmi3_instance *)calloc(1, sizeof *w);
    if (!w) {
        if (logMessage) {
            snprintf(message, sizeof message, "%s: out of memory", function);
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", message);
        }
        return NULL;
    }
    w->environment = instanceEnvironment;
    w->log_message = logMessage;
    fmu_init_instance(&w->core, instanceName, fmi3_log, w, loggingOn != fmi3False);
    return w;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath;
    (void)visible;
    return fmi3_instantiate("fmi3InstantiateModelExchange", 0, instanceName, instantiationToken,
                            loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath;
    (void)visible;
    (void)eventModeUsed; /* hasEventMode="false": the closed loop has no events */
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    return fmi3_instantiate("fmi3InstantiateCoSimulation", 1, instanceName, instantiationToken,
                            loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)clockUpdate;
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)lockPreemption;
    (void)unlockPreemption;
    if (logMessage) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: this FMU does not provide Scheduled "
                   "Execution");
    }
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    free(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    fmu_instance *c;
    (void)toleranceDefined;
    (void)tolerance;
    if (!instance) {
        return fmi3Error;
    }
    c = FMI3_CORE(instance);
    if (fmu_setup_experiment(c, "fmi3EnterInitializationMode", startTime,
                             stopTimeDefined != fmi3False, stopTime)
        != FMU_OK) {
        return fmi3Error;
    }
    return fmi3_status(fmu_enter_initialization(c, "fmi3EnterInitializationMode"));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    if (!instance) {
        return fmi3Error;
    }
    return fmi3_status(fmu_exit_initialization(FMI3_CORE(instance), "fmi3ExitInitializationMode"));
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
#if FMU_CS
    return fmi3_unsupported(instance, "fmi3EnterEventMode",
                            "the closed loop has no events (hasEventMode=\"false\")");
#else
    if (!instance
        || fmu_phase_check(FMI3_CORE(instance), "fmi3EnterEventMode",
                           FMU_IN(FMU_EVENT) | FMU_IN(FMU_CONTINUOUS))
               != FMU_OK) {
        return fmi3Error;
    }
    FMI3_CORE(instance)->phase = FMU_EVENT;
    return fmi3OK;
#endif
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    if (!instance
        || fmu_phase_check(FMI3_CORE(instance), "fmi3Terminate",
                           FMU_IN(FMU_EVENT) | FMU_IN(FMU_CONTINUOUS) | FMU_IN(FMU_STEP)
                               | FMU_IN(FMU_FAILED))
               != FMU_OK) {
        return fmi3Error;
    }
    FMI3_CORE(instance)->phase = FMU_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    if (!instance) {
        return fmi3Error;
    }
    fmu_reset(FMI3_CORE(instance));
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    if (!instance) {
        return fmi3Error;
    }
    if (nValues != nValueReferences) {
        fmu_error(FMI3_CORE(instance),
                  "fmi3GetFloat64: every variable is a scalar: give one value per reference");
        return fmi3Error;
    }
    return fmi3_status(
        fmu_get(FMI3_CORE(instance), "fmi3GetFloat64", valueReferences, nValueReferences, values));
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    if (!instance) {
        return fmi3Error;
    }
    if (nValues != nValueReferences) {
        fmu_error(FMI3_CORE(instance),
                  "fmi3SetFloat64: every variable is a scalar: give one value per reference");
        return fmi3Error;
    }
    return fmi3_status(
        fmu_set(FMI3_CORE(instance), "fmi3SetFloat64", valueReferences, nValueReferences, values));
}

/* the typed accessors of the types this FMU has no variables of */
#define FMI3_NO_TYPE(Kind, Type, Qualifier)                                                        \
    fmi3Status fmi3##Kind##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                                size_t nValueReferences, Qualifier fmi3##Type values[],            \
                                size_t nValues)                                                    \
    {                                                                                              \
        (void)valueReferences;                                                                     \
        (void)values;                                                                              \
        (void)nValues;                                                                             \
        return fmi3_no_variables(instance, "fmi3" #Kind #Type, nValueReferences);                  \
    }
#define FMI3_MUTABLE /* nothing: the getters' values are written */
FMI3_NO_TYPE(Get, Float32, FMI3_MUTABLE)
FMI3_NO_TYPE(Get, Int8, FMI3_MUTABLE)
FMI3_NO_TYPE(Get, UInt8, FMI3_MUTABLE)
FMI3_NO_TYPE(Get, Int16, FMI3_MUTABLE)
FMI3_NO_TYPE(Get, UInt16, FMI3_MUTABLE)
FMI3_NO_TYPE(Get, Int32, FMI3_MUTABLE)
FMI3_NO_TYPE(Get, UInt32, FMI3_MUTABLE)
FMI3_NO_TYPE(Get, Int64, FMI3_MUTABLE)
FMI3_NO_TYPE(Get, UInt64, FMI3_MUTABLE)
FMI3_NO_TYPE(Get, Boolean, FMI3_MUTABLE)
FMI3_NO_TYPE(Get, String, FMI3_MUTABLE)
FMI3_NO_TYPE(Set, Float32, const)
FMI3_NO_TYPE(Set, Int8, const)
FMI3_NO_TYPE(Set, UInt8, const)
FMI3_NO_TYPE(Set, Int16, const)
FMI3_NO_TYPE(Set, UInt16, const)
FMI3_NO_TYPE(Set, Int32, const)
FMI3_NO_TYPE(Set, UInt32, const)
FMI3_NO_TYPE(Set, Int64, const)
FMI3_NO_TYPE(Set, UInt64, const)
FMI3_NO_TYPE(Set, Boolean, const)
FMI3_NO_TYPE(Set, String, const)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return fmi3_no_variables(instance, "fmi3GetBinary", nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return fmi3_no_variables(instance, "fmi3SetBinary", nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    (void)valueReferences;
    (void)values;
    return fmi3_no_variables(instance, "fmi3GetClock", nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    (void)valueReferences;
    (void)values;
    return fmi3_no_variables(instance, "fmi3SetClock", nValueReferences);
}

#define FMI3_NO_DEPENDENCIES                                                                       \
    "the model description gives no dependencies (each output may depend on every input)"

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference;
    (void)nDependencies;
    return fmi3_unsupported(instance, "fmi3GetNumberOfVariableDependencies", FMI3_NO_DEPENDENCIES);
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return fmi3_unsupported(instance, "fmi3GetVariableDependencies", FMI3_NO_DEPENDENCIES);
}

#define FMI3_NO_STATE "the model description has canGetAndSetFMUState=\"false\""

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    (void)FMUState;
    return fmi3_unsupported(instance, "fmi3GetFMUState", FMI3_NO_STATE);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    (void)FMUState;
    return fmi3_unsupported(instance, "fmi3SetFMUState", FMI3_NO_STATE);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    (void)FMUState;
    return fmi3_unsupported(instance, "fmi3FreeFMUState", FMI3_NO_STATE);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    (void)FMUState;
    (void)size;
    return fmi3_unsupported(instance, "fmi3SerializedFMUStateSize", FMI3_NO_STATE);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    (void)FMUState;
    (void)serializedState;
    (void)size;
    return fmi3_unsupported(instance, "fmi3SerializeFMUState", FMI3_NO_STATE);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    (void)serializedState;
    (void)size;
    (void)FMUState;
    return fmi3_unsupported(instance, "fmi3DeserializeFMUState", FMI3_NO_STATE);
}

#define FMI3_NO_DERIVATIVES "the model description claims no directional or adjoint derivatives"

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return fmi3_unsupported(instance, "fmi3GetDirectionalDerivative", FMI3_NO_DERIVATIVES);
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return fmi3_unsupported(instance, "fmi3GetAdjointDerivative", FMI3_NO_DERIVATIVES);
}

#define FMI3_NO_CONFIGURATION "the FMU has no structural parameters"

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return fmi3_unsupported(instance, "fmi3EnterConfigurationMode", FMI3_NO_CONFIGURATION);
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return fmi3_unsupported(instance, "fmi3ExitConfigurationMode", FMI3_NO_CONFIGURATION);
}

#define FMI3_NO_CLOCKS "the FMU has no clocks"

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    return fmi3_unsupported(instance, "fmi3GetIntervalDecimal", FMI3_NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return fmi3_unsupported(instance, "fmi3GetIntervalFraction", FMI3_NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return fmi3_unsupported(instance, "fmi3GetShiftDecimal", FMI3_NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return fmi3_unsupported(instance, "fmi3GetShiftFraction", FMI3_NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    return fmi3_unsupported(instance, "fmi3SetIntervalDecimal", FMI3_NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return fmi3_unsupported(instance, "fmi3SetIntervalFraction", FMI3_NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return fmi3_unsupported(instance, "fmi3SetShiftDecimal", FMI3_NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return fmi3_unsupported(instance, "fmi3SetShiftFraction", FMI3_NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
#if FMU_CS
    return fmi3_unsupported(instance, "fmi3EvaluateDiscreteStates",
                            "the closed loop has no events");
#else
    if (!instance) {
        return fmi3Error;
    }
    return fmi3OK; /* the plant has no discrete states */
#endif
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
#if FMU_CS
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    return fmi3_unsupported(instance, "fmi3UpdateDiscreteStates", "the closed loop has no events");
#else
    if (!instance
        || fmu_phase_check(FMI3_CORE(instance), "fmi3UpdateDiscreteStates", FMU_IN(FMU_EVENT))
               != FMU_OK) {
        return fmi3Error;
    }
    /* the plant has no events: nothing is ever discrete */
    if (discreteStatesNeedUpdate) {
        *discreteStatesNeedUpdate = fmi3False;
    }
    if (terminateSimulation) {
        *terminateSimulation = fmi3False;
    }
    if (nominalsOfContinuousStatesChanged) {
        *nominalsOfContinuousStatesChanged = fmi3False;
    }
    if (valuesOfContinuousStatesChanged) {
        *valuesOfContinuousStatesChanged = fmi3False;
    }
    if (nextEventTimeDefined) {
        *nextEventTimeDefined = fmi3False;
    }
    if (nextEventTime) {
        *nextEventTime = 0;
    }
    return fmi3OK;
#endif
}

#define FMI3_NOT_ME "this FMU is for Co-Simulation"
#define FMI3_NOT_CS "this FMU is for Model Exchange"

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
#if FMU_CS
    return fmi3_unsupported(instance, "fmi3EnterContinuousTimeMode", FMI3_NOT_ME);
#else
    if (!instance
        || fmu_phase_check(FMI3_CORE(instance), "fmi3EnterContinuousTimeMode", FMU_IN(FMU_EVENT))
               != FMU_OK) {
        return fmi3Error;
    }
    FMI3_CORE(instance)->phase = FMU_CONTINUOUS;
    return fmi3OK;
#endif
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
#if FMU_CS
    (void)enterEventMode;
    (void)terminateSimulation;
    return fmi3_unsupported(instance, "fmi3CompletedIntegratorStep", FMI3_NOT_ME);
#else
    if (!instance
        || fmu_phase_check(FMI3_CORE(instance), "fmi3CompletedIntegratorStep",
                           FMU_IN(FMU_CONTINUOUS))
               != FMU_OK
        || !enterEventMode || !terminateSimulation) {
        return fmi3Error;
    }
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
#endif
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
#if FMU_CS
    (void)time;
    return fmi3_unsupported(instance, "fmi3SetTime", FMI3_NOT_ME);
#else
    if (!instance) {
        return fmi3Error;
    }
    return fmi3_status(fmu_set_time(FMI3_CORE(instance), "fmi3SetTime", time));
#endif
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
#if FMU_CS
    (void)continuousStates;
    (void)nContinuousStates;
    return fmi3_unsupported(instance, "fmi3SetContinuousStates", FMI3_NOT_ME);
#else
    if (!instance) {
        return fmi3Error;
    }
    return fmi3_status(fmu_set_states(FMI3_CORE(instance), "fmi3SetContinuousStates",
                                      continuousStates, nContinuousStates));
#endif
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
#if FMU_CS
    (void)derivatives;
    (void)nContinuousStates;
    return fmi3_unsupported(instance, "fmi3GetContinuousStateDerivatives", FMI3_NOT_ME);
#else
    if (!instance) {
        return fmi3Error;
    }
    return fmi3_status(fmu_get_derivatives(FMI3_CORE(instance), "fmi3GetContinuousStateDerivatives",
                                           derivatives, nContinuousStates));
#endif
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators)
{
    (void)eventIndicators;
#if FMU_CS
    (void)nEventIndicators;
    return fmi3_unsupported(instance, "fmi3GetEventIndicators", FMI3_NOT_ME);
#else
    return fmi3_no_variables(instance, "fmi3GetEventIndicators (the plant has none)",
                             nEventIndicators);
#endif
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
#if FMU_CS
    (void)continuousStates;
    (void)nContinuousStates;
    return fmi3_unsupported(instance, "fmi3GetContinuousStates", FMI3_NOT_ME);
#else
    if (!instance) {
        return fmi3Error;
    }
    return fmi3_status(fmu_get_states(FMI3_CORE(instance), "fmi3GetContinuousStates",
                                      continuousStates, nContinuousStates));
#endif
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
#if FMU_CS
    (void)nominals;
    (void)nContinuousStates;
    return fmi3_unsupported(instance, "fmi3GetNominalsOfContinuousStates", FMI3_NOT_ME);
#else
    if (!instance) {
        return fmi3Error;
    }
    return fmi3_status(fmu_get_nominals(FMI3_CORE(instance), "fmi3GetNominalsOfContinuousStates",
                                        nominals, nContinuousStates));
#endif
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    if (!instance || !nEventIndicators) {
        return fmi3Error;
    }
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    if (!instance || !nContinuousStates) {
        return fmi3Error;
    }
#if FMU_CS
    *nContinuousStates = 0;
#else
    *nContinuousStates = FMU_NSTATES;
#endif
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    return fmi3_unsupported(instance, "fmi3EnterStepMode",
                            "the closed loop has no Event Mode: it is in Step Mode after "
                            "initialisation");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return fmi3_unsupported(instance, "fmi3GetOutputDerivatives",
                            "the model description has maxOutputDerivativeOrder=\"0\"");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    (void)noSetFMUStatePriorToCurrentPoint;
#if FMU_CS
    int status;
    if (!instance) {
        return fmi3Error;
    }
    status = fmu_do_step(FMI3_CORE(instance), "fmi3DoStep", currentCommunicationPoint,
                         communicationStepSize);
    if (eventHandlingNeeded) {
        *eventHandlingNeeded = fmi3False;
    }
    if (terminateSimulation) {
        *terminateSimulation = fmi3False;
    }
    if (earlyReturn) {
        *earlyReturn = fmi3False;
    }
    if (lastSuccessfulTime) {
        *lastSuccessfulTime = FMI3_CORE(instance)->time;
    }
    return fmi3_status(status);
#else
    (void)currentCommunicationPoint;
    (void)communicationStepSize;
    (void)eventHandlingNeeded;
    (void)terminateSimulation;
    (void)earlyReturn;
    (void)lastSuccessfulTime;
    return fmi3_unsupported(instance, "fmi3DoStep", FMI3_NOT_CS);
#endif
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference;
    (void)activationTime;
    return fmi3_unsupported(instance, "fmi3ActivateModelPartition",
                            "this FMU does not provide Scheduled Execution");
}
