/* FMI 3.0 Co-Simulation boilerplate: argument and state checks, then calls into the model hooks of
 * model.h. Nothing here knows the physics; a model never rewrites this file. The twin of fmi2_cosim.c:
 * the checks and messages both share are in cosim_common.c, named here after the FMI 3.0 functions;
 * this file holds what FMI 3.0 adds:
 * - the importer's logger takes the text itself (no printf format), and no memory callbacks exist;
 * - fmi3EnterInitializationMode takes the experiment (fmi2SetupExperiment's arguments);
 * - the independent variable "time" (vr_time of config.h) is answered here, from modelTime();
 * - fmi3DoStep reports eventHandlingNeeded, terminateSimulation, earlyReturn (always false) and
 *   lastSuccessfulTime;
 * - Get and Set pass nValues, which must equal nValueReferences (every variable is a scalar).
 * Co-Simulation only, without Event Mode, intermediate update or early return.
 * Longer than 400 lines because FMI 3.0 declares about 90 functions and the library must export every
 * one (fmpy loads them all); most are the few lines that refuse an unsupported call. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cosim_common.h"
#include "fmi3Functions.h"

/* Every entry point checks its instance before touching it:
 * - a NULL instance returns fmi3Error (there is no logger to tell);
 * - a call in a state that does not allow it, or with an argument out of range, logs why, names the
 *   function or the argument, moves the instance to ModelStateError and returns fmi3Error. From
 *   there only fmi3GetFloat64, fmi3SetDebugLogging, fmi3Terminate, fmi3Reset and fmi3FreeInstance
 *   are allowed; fmi3Reset starts over.
 * All state lives in the instance: several instances in one process are independent. */

const char setFloat64Function[] = "fmi3SetFloat64";
const char stepStateName[] = "StepMode";
const char valueReferencesName[] = "valueReferences";

/* An FMI 3.0 instance: what the model sees, then the importer's environment and logger. The model's
 * part comes first, so a ModelInstance pointer is a pointer to its Instance. */
typedef struct {
    ModelInstance model;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback logger; /* may be NULL: then nothing is logged */
} Instance;

/* A shared check's status as FMI 3.0's (the numbers are equal). */
static fmi3Status fmi3(Status status) { return (fmi3Status)status; }

static fmi3Status unsupported(fmi3Instance c, const char *function) {
    return fmi3(notSupported((ModelInstance *)c, function));
}

static fmi3Status noVariable(fmi3Instance c, const char *function, size_t nvr, const fmi3ValueReference vr[]) {
    return fmi3(noSuchVariable((ModelInstance *)c, function, nvr, vr));
}

void sendMessage(ModelInstance *comp, Status status, const char *category, const char *text) {
    const Instance *instance = (const Instance *)comp;
    if (instance->logger == NULL) return;
    instance->logger(instance->environment, fmi3(status), category, text);
}

/* True (and the reason logged) unless the arrays of a Get or Set are usable: given when counted, and as
 * many values as value references, since every variable is a scalar. */
static bool badArrays(ModelInstance *comp, const char *function, const fmi3ValueReference vr[], size_t nvr,
                      const void *values, size_t nValues) {
    if (nvr > 0 && (vr == NULL || values == NULL)) {
        logMessage(comp, Error, "logStatusError", "%s: valueReferences or values is NULL", function);
    } else if (nValues != nvr) {
        logMessage(comp, Error, "logStatusError",
                   "%s: nValues %lu differs from nValueReferences %lu (every variable is a scalar)", function,
                   (unsigned long)nValues, (unsigned long)nvr);
    } else {
        return false;
    }
    fail(comp, Error);
    return true;
}

/* Log through a logger that has no instance yet (instantiation refused). */
static void refuse(fmi3LogMessageCallback logger, fmi3InstanceEnvironment environment, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static void refuse(fmi3LogMessageCallback logger, fmi3InstanceEnvironment environment, const char *format, ...) {
    char message[MESSAGE_CAPACITY];
    va_list args;
    if (logger == NULL) return;
    va_start(args, format);
    vsnprintf(message, sizeof(message), format, args);
    va_end(args);
    logger(environment, fmi3Error, "logStatusError", message);
}

/* ---- Inquire version number and set debug logging ---- */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    return fmi3(setDebugLogging((ModelInstance *)c, "fmi3SetDebugLogging", loggingOn, nCategories, categories));
}

/* ---- Creation and destruction ---- */
fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    refuse(logMessage, instanceEnvironment, "fmi3InstantiateModelExchange: only Co-Simulation is supported");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance *instance;
    ModelInstance *comp;
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* allowed or not, this FMU never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate; /* never called: no variable has intermediateUpdate */
    if (instantiationToken == NULL || strcmp(instantiationToken, MODEL_INSTANTIATION_TOKEN) != 0) {
        refuse(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation: wrong instantiationToken %.200s, expected %s",
               instantiationToken == NULL ? "(null)" : instantiationToken, MODEL_INSTANTIATION_TOKEN);
        return NULL;
    }
    if (eventModeUsed) {
        refuse(logMessage, instanceEnvironment,
               "fmi3InstantiateCoSimulation: eventModeUsed is not supported (the FMU has no Event Mode)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        refuse(logMessage, instanceEnvironment,
               "fmi3InstantiateCoSimulation: no variable can be an intermediate variable, %lu requested",
               (unsigned long)nRequiredIntermediateVariables);
        return NULL;
    }
    if (instanceName == NULL || instanceName[0] == '\0') instanceName = "instance";
    instance = (Instance *)calloc(1, sizeof(Instance));
    if (instance == NULL) return NULL;
    comp = &instance->model;
    comp->instanceName = (char *)calloc(1 + strlen(instanceName), sizeof(char));
    if (comp->instanceName == NULL) {
        free(instance);
        return NULL;
    }
    strcpy(comp->instanceName, instanceName);
    instance->environment = instanceEnvironment;
    instance->logger = logMessage;
    comp->loggingOn = loggingOn ? true : false;
    startOver(comp);
    return comp;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    refuse(logMessage, instanceEnvironment, "fmi3InstantiateScheduledExecution: only Co-Simulation is supported");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return;
    free(instance->model.instanceName);
    free(instance);
}

/* ---- Initialisation, termination, reset ---- */
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    ModelInstance *comp = (ModelInstance *)c;
    if (invalidState(comp, "fmi3EnterInitializationMode", MASK(ModelStateInstantiated))) return fmi3Error;
    if (setupExperiment(comp, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime) != OK) return fmi3Error;
    comp->state = ModelStateInitializationMode;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    return fmi3(exitInitializationMode((ModelInstance *)c, "fmi3ExitInitializationMode")); /* into Step Mode */
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) { return unsupported(c, "fmi3EnterEventMode"); }

fmi3Status fmi3Terminate(fmi3Instance c) { return fmi3(terminateInstance((ModelInstance *)c, "fmi3Terminate")); }

fmi3Status fmi3Reset(fmi3Instance c) { return fmi3(resetInstance((ModelInstance *)c, "fmi3Reset")); }

/* ---- Getting and setting variable values ---- */
fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues) {
    ModelInstance *comp = (ModelInstance *)c;
    size_t i;
    if (invalidState(comp, "fmi3GetFloat64", ANY_STATE)) return fmi3Error;
    if (badArrays(comp, "fmi3GetFloat64", vr, nvr, values, nValues)) return fmi3Error;
    for (i = 0; i < nvr; i++) {
        Status status;
        if (vr[i] == vr_time) {
            values[i] = modelTime(comp);
            continue;
        }
        status = getFloat64(comp, vr[i], &values[i]);
        if (status >= Error) return fmi3(fail(comp, status));
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[],
                          size_t nValues) {
    ModelInstance *comp = (ModelInstance *)c;
    size_t i;
    if (invalidState(comp, "fmi3SetFloat64", SETUP_STATES | MASK(ModelStateStepComplete))) return fmi3Error;
    if (badArrays(comp, "fmi3SetFloat64", vr, nvr, values, nValues)) return fmi3Error;
    for (i = 0; i < nvr; i++) {
        Status status;
        if (vr[i] == vr_time) {
            logMessage(comp, Error, "logStatusError",
                       "Set Float64 is not allowed for value reference %u (time, the independent variable)",
                       (unsigned)vr[i]);
            return fmi3(fail(comp, Error));
        }
        status = setFloat64(comp, vr[i], values[i]);
        if (status >= Error) return fmi3(fail(comp, status));
    }
    return fmi3OK;
}

/* The types without variables: every one refuses any value reference and accepts none. */
#define NO_SUCH_GET(NAME, TYPE)                                                                          \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, TYPE values[], size_t nValues) { \
        (void)values;                                                                                    \
        (void)nValues;                                                                                   \
        return noVariable(c, #NAME, nvr, vr);                                                            \
    }
#define NO_SUCH_SET(NAME, TYPE)                                                                          \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const TYPE values[],       \
                    size_t nValues) {                                                                    \
        (void)values;                                                                                    \
        (void)nValues;                                                                                   \
        return noVariable(c, #NAME, nvr, vr);                                                            \
    }
NO_SUCH_GET(fmi3GetFloat32, fmi3Float32)
NO_SUCH_GET(fmi3GetInt8, fmi3Int8)
NO_SUCH_GET(fmi3GetUInt8, fmi3UInt8)
NO_SUCH_GET(fmi3GetInt16, fmi3Int16)
NO_SUCH_GET(fmi3GetUInt16, fmi3UInt16)
NO_SUCH_GET(fmi3GetInt32, fmi3Int32)
NO_SUCH_GET(fmi3GetUInt32, fmi3UInt32)
NO_SUCH_GET(fmi3GetInt64, fmi3Int64)
NO_SUCH_GET(fmi3GetUInt64, fmi3UInt64)
NO_SUCH_GET(fmi3GetBoolean, fmi3Boolean)
NO_SUCH_GET(fmi3GetString, fmi3String)
NO_SUCH_SET(fmi3SetFloat32, fmi3Float32)
NO_SUCH_SET(fmi3SetInt8, fmi3Int8)
NO_SUCH_SET(fmi3SetUInt8, fmi3UInt8)
NO_SUCH_SET(fmi3SetInt16, fmi3Int16)
NO_SUCH_SET(fmi3SetUInt16, fmi3UInt16)
NO_SUCH_SET(fmi3SetInt32, fmi3Int32)
NO_SUCH_SET(fmi3SetUInt32, fmi3UInt32)
NO_SUCH_SET(fmi3SetInt64, fmi3Int64)
NO_SUCH_SET(fmi3SetUInt64, fmi3UInt64)
NO_SUCH_SET(fmi3SetBoolean, fmi3Boolean)
NO_SUCH_SET(fmi3SetString, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return noVariable(c, "fmi3GetBinary", nvr, vr);
}
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return noVariable(c, "fmi3SetBinary", nvr, vr);
}
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    (void)values;
    return noVariable(c, "fmi3GetClock", nvr, vr);
}
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    (void)values;
    return noVariable(c, "fmi3SetClock", nvr, vr);
}

/* ---- Variable dependencies, FMU state, partial derivatives: not supported (capability flags say so) ---- */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    return unsupported(c, "fmi3GetNumberOfVariableDependencies");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return unsupported(c, "fmi3GetVariableDependencies");
}
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
    (void)FMUState;
    return unsupported(c, "fmi3GetFMUState");
}
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState) {
    (void)FMUState;
    return unsupported(c, "fmi3SetFMUState");
}
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
    (void)FMUState;
    return unsupported(c, "fmi3FreeFMUState");
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState, size_t *size) {
    (void)FMUState;
    (void)size;
    return unsupported(c, "fmi3SerializedFMUStateSize");
}
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) {
    (void)FMUState;
    (void)serializedState;
    (void)size;
    return unsupported(c, "fmi3SerializeFMUState");
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    (void)serializedState;
    (void)size;
    (void)FMUState;
    return unsupported(c, "fmi3DeserializeFMUState");
}
/* The directional and the adjoint derivative: one signature, neither supported. */
#define NO_DERIVATIVE(NAME)                                                                                   \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,                    \
                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, \
                    fmi3Float64 sensitivity[], size_t nSensitivity) {                                          \
        (void)unknowns;                                                                                       \
        (void)nUnknowns;                                                                                      \
        (void)knowns;                                                                                         \
        (void)nKnowns;                                                                                        \
        (void)seed;                                                                                           \
        (void)nSeed;                                                                                          \
        (void)sensitivity;                                                                                    \
        (void)nSensitivity;                                                                                   \
        return unsupported(c, #NAME);                                                                         \
    }
NO_DERIVATIVE(fmi3GetDirectionalDerivative)
NO_DERIVATIVE(fmi3GetAdjointDerivative)

/* ---- Configuration mode, clocks, discrete states: none in this model ---- */
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) {
    return unsupported(c, "fmi3EnterConfigurationMode");
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) {
    return unsupported(c, "fmi3ExitConfigurationMode");
}
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)vr;
    (void)nvr;
    (void)intervals;
    (void)qualifiers;
    return unsupported(c, "fmi3GetIntervalDecimal");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return unsupported(c, "fmi3GetIntervalFraction");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]) {
    (void)vr;
    (void)nvr;
    (void)shifts;
    return unsupported(c, "fmi3GetShiftDecimal");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return unsupported(c, "fmi3GetShiftFraction");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[]) {
    (void)vr;
    (void)nvr;
    (void)intervals;
    return unsupported(c, "fmi3SetIntervalDecimal");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return unsupported(c, "fmi3SetIntervalFraction");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[]) {
    (void)vr;
    (void)nvr;
    (void)shifts;
    return unsupported(c, "fmi3SetShiftDecimal");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return unsupported(c, "fmi3SetShiftFraction");
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) {
    return unsupported(c, "fmi3EvaluateDiscreteStates");
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    return unsupported(c, "fmi3UpdateDiscreteStates");
}

/* ---- Model Exchange functions: present so the library links as FMI 3.0, but CS only ---- */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    return unsupported(c, "fmi3EnterContinuousTimeMode");
}
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    return unsupported(c, "fmi3CompletedIntegratorStep");
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time) {
    (void)time;
    return unsupported(c, "fmi3SetTime");
}
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    return unsupported(c, "fmi3SetContinuousStates");
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nContinuousStates) {
    (void)derivatives;
    (void)nContinuousStates;
    return unsupported(c, "fmi3GetContinuousStateDerivatives");
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators;
    (void)nEventIndicators;
    return unsupported(c, "fmi3GetEventIndicators");
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    return unsupported(c, "fmi3GetContinuousStates");
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nContinuousStates) {
    (void)nominals;
    (void)nContinuousStates;
    return unsupported(c, "fmi3GetNominalsOfContinuousStates");
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return unsupported(c, "fmi3GetNumberOfEventIndicators");
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return unsupported(c, "fmi3GetNumberOfContinuousStates");
}

/* ---- Co-Simulation ---- */
fmi3Status fmi3EnterStepMode(fmi3Instance c) {
    return unsupported(c, "fmi3EnterStepMode"); /* reached only from Event Mode */
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues) {
    (void)vr;
    (void)nvr;
    (void)orders;
    (void)values;
    (void)nValues;
    return unsupported(c, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    ModelInstance *comp = (ModelInstance *)c;
    fmi3Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (invalidState(comp, "fmi3DoStep", MASK(ModelStateStepComplete))) return fmi3Error;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL ||
        lastSuccessfulTime == NULL) {
        logMessage(comp, Error, "logStatusError",
                   "fmi3DoStep: eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime is NULL");
        return fmi3(fail(comp, Error));
    }
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = modelTime(comp);
    status = fmi3(checkedStep(comp, currentCommunicationPoint, communicationStepSize));
    *lastSuccessfulTime = modelTime(comp); /* unchanged when the step was refused */
    return status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    return unsupported(c, "fmi3ActivateModelPartition");
}
