/* flexarm C runtime: the FMI 2.0 functions of an arm's FMU over flexarm_fmu.c's core. Every
   function of the standard is defined (an importer may look up all of them); those of the other
   kind, and those of capabilities the model description does not claim (FMU state,
   directional derivatives, asynchronous steps), return fmi2Error with a message in words. */
#include <stdlib.h>

#include "fmi2Functions.h"

typedef struct {
    fmu_instance core;
    fmi2CallbackFunctions callbacks;
} fmi2_instance;

static void fmi2_log(void *wrapper, int status, const char *category, const char *message)
{
    fmi2_instance *w = (fmi2_instance *)wrapper;
    if (w->callbacks.logger) {
        /* the message as an argument, never as the format: it may hold a '%' */
        w->callbacks.logger(w->callbacks.componentEnvironment, w->core.name, (fmi2Status)status,
                            category, "%s", message);
    }
}

static fmi2Status fmi2_status(int status)
{
    return status == FMU_OK ? fmi2OK : status == FMU_DISCARD ? fmi2Discard : fmi2Error;
}

#define FMI2_CORE(c) (&((fmi2_instance *)(c))->core)

/* A function this FMU does not provide: fmi2Error, and a message naming it. */
static fmi2Status fmi2_unsupported(fmi2Component c, const char *function, const char *why)
{
    char message[256];
    if (!c) {
        return fmi2Error;
    }
    snprintf(message, sizeof message, "%s is not supported: %s", function, why);
    fmu_error(FMI2_CORE(c), message);
    return fmi2Error;
}

/* Typed getters and setters of a type the FMU has no variable of: only an empty call is valid. */
static fmi2Status fmi2_no_variables(fmi2Component c, const char *function, size_t nvr)
{
    char message[256];
    if (!c) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    snprintf(message, sizeof message, "%s: this FMU has only Real variables", function);
    fmu_error(FMI2_CORE(c), message);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    (void)nCategories;
    (void)categories;
    if (!c) {
        return fmi2Error;
    }
    FMI2_CORE(c)->logging = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    fmi2_instance *w;
    const char *problem = 0;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) {
        return NULL; /* no callbacks: nothing to allocate with, nobody to tell */
    }
    if (fmuType != (FMU_CS ? fmi2CoSimulation : fmi2ModelExchange)) {
        problem = FMU_CS ? "this FMU is for Co-Simulation only (the closed loop of a scenario)"
                         : "this FMU is for Model Exchange only (the plant)";
    } else if (!fmuGUID || strcmp(fmuGUID, FMU_INSTANTIATION_TOKEN) != 0) {
        problem = "the GUID is not this FMU's: its modelDescription.xml and binary do not match";
    } else if (!instanceName || !instanceName[0]) {
        problem = "the instance has no name";
    }
    if (problem) {
        if (functions->logger) {
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "",
                              fmi2Error, "logStatusError", "fmi2Instantiate: %s", problem);
        }
        return NULL;
    }
    w = (fmi2_instance *)functions->allocateMemory(1, sizeof *w);
    if (!w) {
        if (functions->logger) {
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "fmi2Instantiate: out of memory");
        }
        return NULL;
    }
    w->callbacks = *functions;
    fmu_init_instance(&w->core, instanceName, fmi2_log, w, loggingOn != fmi2False);
    return w;
}

void fmi2FreeInstance(fmi2Component c)
{
    fmi2_instance *w = (fmi2_instance *)c;
    if (w) {
        w->callbacks.freeMemory(w);
    }
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    if (!c) {
        return fmi2Error;
    }
    return fmi2_status(fmu_setup_experiment(FMI2_CORE(c), "fmi2SetupExperiment", startTime,
                                            stopTimeDefined != fmi2False, stopTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    if (!c) {
        return fmi2Error;
    }
    return fmi2_status(fmu_enter_initialization(FMI2_CORE(c), "fmi2EnterInitializationMode"));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    if (!c) {
        return fmi2Error;
    }
    return fmi2_status(fmu_exit_initialization(FMI2_CORE(c), "fmi2ExitInitializationMode"));
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    if (!c
        || fmu_phase_check(FMI2_CORE(c), "fmi2Terminate",
                           FMU_IN(FMU_EVENT) | FMU_IN(FMU_CONTINUOUS) | FMU_IN(FMU_STEP)
                               | FMU_IN(FMU_FAILED))
               != FMU_OK) {
        return fmi2Error;
    }
    FMI2_CORE(c)->phase = FMU_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    if (!c) {
        return fmi2Error;
    }
    fmu_reset(FMI2_CORE(c));
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    if (!c) {
        return fmi2Error;
    }
    return fmi2_status(fmu_get(FMI2_CORE(c), "fmi2GetReal", vr, nvr, value));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    if (!c) {
        return fmi2Error;
    }
    return fmi2_status(fmu_set(FMI2_CORE(c), "fmi2SetReal", vr, nvr, value));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    (void)vr;
    (void)value;
    return fmi2_no_variables(c, "fmi2GetInteger", nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    (void)vr;
    (void)value;
    return fmi2_no_variables(c, "fmi2GetBoolean", nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)vr;
    (void)value;
    return fmi2_no_variables(c, "fmi2GetString", nvr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    (void)vr;
    (void)value;
    return fmi2_no_variables(c, "fmi2SetInteger", nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    (void)vr;
    (void)value;
    return fmi2_no_variables(c, "fmi2SetBoolean", nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)vr;
    (void)value;
    return fmi2_no_variables(c, "fmi2SetString", nvr);
}

#define FMI2_NO_STATE "the model description has canGetAndSetFMUstate=\"false\""

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)FMUstate;
    return fmi2_unsupported(c, "fmi2GetFMUstate", FMI2_NO_STATE);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    (void)FMUstate;
    return fmi2_unsupported(c, "fmi2SetFMUstate", FMI2_NO_STATE);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)FMUstate;
    return fmi2_unsupported(c, "fmi2FreeFMUstate", FMI2_NO_STATE);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    (void)FMUstate;
    (void)size;
    return fmi2_unsupported(c, "fmi2SerializedFMUstateSize", FMI2_NO_STATE);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return fmi2_unsupported(c, "fmi2SerializeFMUstate", FMI2_NO_STATE);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return fmi2_unsupported(c, "fmi2DeSerializeFMUstate", FMI2_NO_STATE);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return fmi2_unsupported(c, "fmi2GetDirectionalDerivative",
                            "the model description has providesDirectionalDerivative=\"false\"");
}

/* ---- Model Exchange ---- */

#define FMI2_NOT_ME "this FMU is for Co-Simulation"
#define FMI2_NOT_CS "this FMU is for Model Exchange"

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
#if FMU_CS
    return fmi2_unsupported(c, "fmi2EnterEventMode", FMI2_NOT_ME);
#else
    if (!c
        || fmu_phase_check(FMI2_CORE(c), "fmi2EnterEventMode",
                           FMU_IN(FMU_EVENT) | FMU_IN(FMU_CONTINUOUS))
               != FMU_OK) {
        return fmi2Error;
    }
    FMI2_CORE(c)->phase = FMU_EVENT;
    return fmi2OK;
#endif
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
#if FMU_CS
    (void)eventInfo;
    return fmi2_unsupported(c, "fmi2NewDiscreteStates", FMI2_NOT_ME);
#else
    if (!c || fmu_phase_check(FMI2_CORE(c), "fmi2NewDiscreteStates", FMU_IN(FMU_EVENT)) != FMU_OK
        || !eventInfo) {
        return fmi2Error;
    }
    /* the plant has no events: nothing is ever discrete */
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0;
    return fmi2OK;
#endif
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
#if FMU_CS
    return fmi2_unsupported(c, "fmi2EnterContinuousTimeMode", FMI2_NOT_ME);
#else
    if (!c
        || fmu_phase_check(FMI2_CORE(c), "fmi2EnterContinuousTimeMode", FMU_IN(FMU_EVENT))
               != FMU_OK) {
        return fmi2Error;
    }
    FMI2_CORE(c)->phase = FMU_CONTINUOUS;
    return fmi2OK;
#endif
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
#if FMU_CS
    (void)enterEventMode;
    (void)terminateSimulation;
    return fmi2_unsupported(c, "fmi2CompletedIntegratorStep", FMI2_NOT_ME);
#else
    if (!c
        || fmu_phase_check(FMI2_CORE(c), "fmi2CompletedIntegratorStep", FMU_IN(FMU_CONTINUOUS))
               != FMU_OK
        || !enterEventMode || !terminateSimulation) {
        return fmi2Error;
    }
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
#endif
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
#if FMU_CS
    (void)time;
    return fmi2_unsupported(c, "fmi2SetTime", FMI2_NOT_ME);
#else
    if (!c) {
        return fmi2Error;
    }
    return fmi2_status(fmu_set_time(FMI2_CORE(c), "fmi2SetTime", time));
#endif
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
#if FMU_CS
    (void)x;
    (void)nx;
    return fmi2_unsupported(c, "fmi2SetContinuousStates", FMI2_NOT_ME);
#else
    if (!c) {
        return fmi2Error;
    }
    return fmi2_status(fmu_set_states(FMI2_CORE(c), "fmi2SetContinuousStates", x, nx));
#endif
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
#if FMU_CS
    (void)derivatives;
    (void)nx;
    return fmi2_unsupported(c, "fmi2GetDerivatives", FMI2_NOT_ME);
#else
    if (!c) {
        return fmi2Error;
    }
    return fmi2_status(fmu_get_derivatives(FMI2_CORE(c), "fmi2GetDerivatives", derivatives, nx));
#endif
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    (void)eventIndicators;
#if FMU_CS
    (void)ni;
    return fmi2_unsupported(c, "fmi2GetEventIndicators", FMI2_NOT_ME);
#else
    return fmi2_no_variables(c, "fmi2GetEventIndicators (the plant has none)", ni);
#endif
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
#if FMU_CS
    (void)x;
    (void)nx;
    return fmi2_unsupported(c, "fmi2GetContinuousStates", FMI2_NOT_ME);
#else
    if (!c) {
        return fmi2Error;
    }
    return fmi2_status(fmu_get_states(FMI2_CORE(c), "fmi2GetContinuousStates", x, nx));
#endif
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
#if FMU_CS
    (void)x_nominal;
    (void)nx;
    return fmi2_unsupported(c, "fmi2GetNominalsOfContinuousStates", FMI2_NOT_ME);
#else
    if (!c) {
        return fmi2Error;
    }
    return fmi2_status(
        fmu_get_nominals(FMI2_CORE(c), "fmi2GetNominalsOfContinuousStates", x_nominal, nx));
#endif
}

/* ---- Co-Simulation ---- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fmi2_unsupported(c, "fmi2SetRealInputDerivatives",
                            "the model description has canInterpolateInputs=\"false\"");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fmi2_unsupported(c, "fmi2GetRealOutputDerivatives",
                            "the model description has maxOutputDerivativeOrder=\"0\"");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
#if FMU_CS
    if (!c) {
        return fmi2Error;
    }
    return fmi2_status(
        fmu_do_step(FMI2_CORE(c), "fmi2DoStep", currentCommunicationPoint, communicationStepSize));
#else
    (void)currentCommunicationPoint;
    (void)communicationStepSize;
    return fmi2_unsupported(c, "fmi2DoStep", FMI2_NOT_CS);
#endif
}

#define FMI2_SYNCHRONOUS "doStep always completes before it returns (no asynchronous steps)"

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return fmi2_unsupported(c, "fmi2CancelStep", FMI2_SYNCHRONOUS);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s;
    (void)value;
    return fmi2_unsupported(c, "fmi2GetStatus", FMI2_SYNCHRONOUS);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
#if FMU_CS
    if (c && s == fmi2LastSuccessfulTime && value) {
        *value = FMI2_CORE(c)->time;
        return fmi2OK;
    }
#endif
    (void)s;
    (void)value;
    return fmi2_unsupported(c, "fmi2GetRealStatus",
                            "only fmi2LastSuccessfulTime, of Co-Simulation");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    return fmi2_unsupported(c, "fmi2GetIntegerStatus", FMI2_SYNCHRONOUS);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
#if FMU_CS
    if (c && s == fmi2Terminated && value) {
        *value = fmi2False; /* the closed loop runs as long as it is stepped */
        return fmi2OK;
    }
#endif
    (void)s;
    (void)value;
    return fmi2_unsupported(c, "fmi2GetBooleanStatus", "only fmi2Terminated, of Co-Simulation");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    return fmi2_unsupported(c, "fmi2GetStringStatus", FMI2_SYNCHRONOUS);
}
