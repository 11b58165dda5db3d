/* FMI 3.0 Co-Simulation boilerplate: argument and state checks, then calls into the model hooks of
 * model.h. Nothing here knows the physics; a model never rewrites this file. The twin of fmi2_cosim.c:
 * the same checks and messages, named after the FMI 3.0 functions, with what FMI 3.0 adds:
 * - the importer's logger takes the text itself (no printf format), and no memory callbacks exist;
 * - fmi3EnterInitializationMode takes the experiment (fmi2SetupExperiment's arguments);
 * - the independent variable "time" (vr_time of config.h) is answered here, from modelTime();
 * - fmi3DoStep reports eventHandlingNeeded, terminateSimulation, earlyReturn (always false) and
 *   lastSuccessfulTime;
 * - Get and Set pass nValues, which must equal nValueReferences (every variable is a scalar).
 * Co-Simulation only, without Event Mode, intermediate update or early return. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "model.h"

#define MESSAGE_CAPACITY 1024
#define STATE_LIST_CAPACITY 128

/* Every entry point checks its instance before touching it:
 * - a NULL instance returns fmi3Error (there is no logger to tell);
 * - a call in a state that does not allow it, or with an argument out of range, logs why, names the
 *   function or the argument, moves the instance to ModelStateError and returns fmi3Error. From
 *   there only fmi3GetFloat64, fmi3SetDebugLogging, fmi3Terminate, fmi3Reset and fmi3FreeInstance
 *   are allowed; fmi3Reset starts over.
 * All state lives in the instance: several instances in one process are independent. */

#define MASK(s) (1u << (s))
#define ANY_STATE (MASK(ModelStateInstantiated) | MASK(ModelStateInitializationMode) | \
                   MASK(ModelStateStepComplete) | MASK(ModelStateTerminated) | MASK(ModelStateError))
#define SETUP_STATES (MASK(ModelStateInstantiated) | MASK(ModelStateInitializationMode))

static const char *const stateNames[] = {
    [ModelStateInstantiated] = "Instantiated", [ModelStateInitializationMode] = "InitializationMode",
    [ModelStateStepComplete] = "StepMode", [ModelStateTerminated] = "Terminated",
    [ModelStateError] = "Error"};
#define N_MODEL_STATES ((int)(sizeof(stateNames) / sizeof(stateNames[0])))

const char setFloat64Function[] = "fmi3SetFloat64";

const char *modelStateName(ModelState state) {
    return (int)state >= 0 && (int)state < N_MODEL_STATES ? stateNames[state] : "unknown";
}

/* An FMI 3.0 instance: what the model sees, then the importer's environment and logger. The model's
 * part comes first, so a ModelInstance pointer is a pointer to its Instance. */
typedef struct {
    ModelInstance model;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback logger; /* may be NULL: then nothing is logged */
} Instance;

void logMessage(ModelInstance *comp, Status status, const char *category, const char *format, ...) {
    char message[MESSAGE_CAPACITY];
    const Instance *instance = (const Instance *)comp;
    va_list args;
    if (comp == NULL || instance->logger == NULL) return;
    if (!comp->loggingOn && status < Error) return;
    va_start(args, format);
    vsnprintf(message, sizeof(message), format, args);
    va_end(args);
    instance->logger(instance->environment, (fmi3Status)status, category, message);
}

static fmi3Status fail(ModelInstance *comp, fmi3Status status) {
    if (comp != NULL && status >= fmi3Error) comp->state = ModelStateError;
    return status;
}

/* A hook's status as FMI 3.0's (the numbers are equal), the instance in ModelStateError on an error. */
static fmi3Status failHook(ModelInstance *comp, Status status) { return fail(comp, (fmi3Status)status); }

/* True (and the instance in ModelStateError, the reason logged) unless comp is a live instance in
 * one of the `allowed` states. */
static bool invalidState(ModelInstance *comp, const char *function, unsigned allowed) {
    char list[STATE_LIST_CAPACITY];
    size_t used = 0;
    int s;
    if (comp == NULL) return true;
    if ((MASK(comp->state) & allowed) != 0u) return false;
    list[0] = '\0';
    for (s = 0; s < N_MODEL_STATES && used < sizeof(list); s++) {
        if ((allowed & MASK(s)) == 0u) continue;
        used += (size_t)snprintf(list + used, sizeof(list) - used, "%s%s", used > 0 ? ", " : "", stateNames[s]);
    }
    logMessage(comp, Error, "logStatusError", "%s is not allowed in state %s (allowed: %s)", function,
               modelStateName(comp->state), list);
    fail(comp, fmi3Error);
    return true;
}

/* True (and the reason logged) when a double argument is NaN or infinite. */
static bool notFinite(ModelInstance *comp, const char *name, double value) {
    if (isfinite(value)) return false;
    logMessage(comp, Error, "logStatusError", "%s must be finite, got %g", name, value);
    fail(comp, fmi3Error);
    return true;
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
    fail(comp, fmi3Error);
    return true;
}

/* Get or set of a type the model has none of: zero variables are fine, any other count is an error. */
static fmi3Status noSuchVariable(ModelInstance *comp, const char *function, size_t nvr,
                                 const fmi3ValueReference vr[]) {
    if (invalidState(comp, function, ANY_STATE)) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    if (vr == NULL) {
        logMessage(comp, Error, "logStatusError", "%s: valueReferences is NULL", function);
    } else {
        logMessage(comp, Error, "logStatusError",
                   "%s: the model has no variable of this type, value reference %u", function, (unsigned)vr[0]);
    }
    return fail(comp, fmi3Error);
}

static fmi3Status notSupported(ModelInstance *comp, const char *function) {
    if (comp == NULL) return fmi3Error;
    logMessage(comp, Error, "logStatusError", "%s is not supported by this FMU", function);
    return fail(comp, fmi3Error);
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
    ModelInstance *comp = (ModelInstance *)c;
    if (invalidState(comp, "fmi3SetDebugLogging", ANY_STATE)) return fmi3Error;
    if (nCategories > 0 && categories == NULL) {
        logMessage(comp, Error, "logStatusError", "fmi3SetDebugLogging: categories is NULL, nCategories %lu",
                   (unsigned long)nCategories);
        return fail(comp, fmi3Error);
    }
    comp->loggingOn = loggingOn ? true : false;
    return fmi3OK;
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
    comp->state = ModelStateInstantiated;
    comp->startTime = 0.0;
    setStartValues(comp);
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
    if (notFinite(comp, "startTime", startTime)) return fmi3Error;
    if (toleranceDefined && !(isfinite(tolerance) && tolerance > 0.0)) {
        logMessage(comp, Error, "logStatusError", "tolerance must be finite and > 0, got %.17g", tolerance);
        return fail(comp, fmi3Error);
    }
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime)) {
        logMessage(comp, Error, "logStatusError", "stopTime must be finite and >= startTime %.17g, got %.17g",
                   startTime, stopTime);
        return fail(comp, fmi3Error);
    }
    comp->startTime = startTime; /* the model steps on its own grid and does not stop at stopTime */
    comp->state = ModelStateInitializationMode;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    ModelInstance *comp = (ModelInstance *)c;
    Status status;
    if (invalidState(comp, "fmi3ExitInitializationMode", MASK(ModelStateInitializationMode))) return fmi3Error;
    status = initializeModel(comp);
    if (status >= Error) return failHook(comp, status);
    comp->state = ModelStateStepComplete; /* Step Mode: eventModeUsed is always false */
    return (fmi3Status)status;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) { return notSupported((ModelInstance *)c, "fmi3EnterEventMode"); }

fmi3Status fmi3Terminate(fmi3Instance c) {
    ModelInstance *comp = (ModelInstance *)c;
    if (invalidState(comp, "fmi3Terminate", MASK(ModelStateStepComplete) | MASK(ModelStateError))) return fmi3Error;
    comp->state = ModelStateTerminated;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance c) {
    ModelInstance *comp = (ModelInstance *)c;
    if (invalidState(comp, "fmi3Reset", ANY_STATE)) return fmi3Error;
    comp->state = ModelStateInstantiated;
    comp->startTime = 0.0;
    setStartValues(comp);
    return fmi3OK;
}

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
        if (status >= Error) return failHook(comp, status);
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
            return fail(comp, fmi3Error);
        }
        status = setFloat64(comp, vr[i], values[i]);
        if (status >= Error) return failHook(comp, status);
    }
    return fmi3OK;
}

/* The types without variables: every one refuses any value reference and accepts none. */
#define NO_SUCH_GET(NAME, TYPE)                                                                          \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, TYPE values[], size_t nValues) { \
        (void)values;                                                                                    \
        (void)nValues;                                                                                   \
        return noSuchVariable((ModelInstance *)c, #NAME, nvr, vr);                                       \
    }
#define NO_SUCH_SET(NAME, TYPE)                                                                          \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const TYPE values[],       \
                    size_t nValues) {                                                                    \
        (void)values;                                                                                    \
        (void)nValues;                                                                                   \
        return noSuchVariable((ModelInstance *)c, #NAME, nvr, vr);                                       \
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
    return noSuchVariable((ModelInstance *)c, "fmi3GetBinary", nvr, vr);
}
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return noSuchVariable((ModelInstance *)c, "fmi3SetBinary", nvr, vr);
}
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    (void)values;
    return noSuchVariable((ModelInstance *)c, "fmi3GetClock", nvr, vr);
}
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    (void)values;
    return noSuchVariable((ModelInstance *)c, "fmi3SetClock", nvr, vr);
}

/* ---- Variable dependencies, FMU state, partial derivatives: not supported (capability flags say so) ---- */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    return notSupported((ModelInstance *)c, "fmi3GetNumberOfVariableDependencies");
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
    return notSupported((ModelInstance *)c, "fmi3GetVariableDependencies");
}
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
    (void)FMUState;
    return notSupported((ModelInstance *)c, "fmi3GetFMUState");
}
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState) {
    (void)FMUState;
    return notSupported((ModelInstance *)c, "fmi3SetFMUState");
}
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
    (void)FMUState;
    return notSupported((ModelInstance *)c, "fmi3FreeFMUState");
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState, size_t *size) {
    (void)FMUState;
    (void)size;
    return notSupported((ModelInstance *)c, "fmi3SerializedFMUStateSize");
}
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) {
    (void)FMUState;
    (void)serializedState;
    (void)size;
    return notSupported((ModelInstance *)c, "fmi3SerializeFMUState");
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    (void)serializedState;
    (void)size;
    (void)FMUState;
    return notSupported((ModelInstance *)c, "fmi3DeserializeFMUState");
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return notSupported((ModelInstance *)c, "fmi3GetDirectionalDerivative");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return notSupported((ModelInstance *)c, "fmi3GetAdjointDerivative");
}

/* ---- Configuration mode, clocks, discrete states: none in this model ---- */
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) {
    return notSupported((ModelInstance *)c, "fmi3EnterConfigurationMode");
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) {
    return notSupported((ModelInstance *)c, "fmi3ExitConfigurationMode");
}
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)vr;
    (void)nvr;
    (void)intervals;
    (void)qualifiers;
    return notSupported((ModelInstance *)c, "fmi3GetIntervalDecimal");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return notSupported((ModelInstance *)c, "fmi3GetIntervalFraction");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]) {
    (void)vr;
    (void)nvr;
    (void)shifts;
    return notSupported((ModelInstance *)c, "fmi3GetShiftDecimal");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return notSupported((ModelInstance *)c, "fmi3GetShiftFraction");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[]) {
    (void)vr;
    (void)nvr;
    (void)intervals;
    return notSupported((ModelInstance *)c, "fmi3SetIntervalDecimal");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return notSupported((ModelInstance *)c, "fmi3SetIntervalFraction");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[]) {
    (void)vr;
    (void)nvr;
    (void)shifts;
    return notSupported((ModelInstance *)c, "fmi3SetShiftDecimal");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return notSupported((ModelInstance *)c, "fmi3SetShiftFraction");
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) {
    return notSupported((ModelInstance *)c, "fmi3EvaluateDiscreteStates");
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
    return notSupported((ModelInstance *)c, "fmi3UpdateDiscreteStates");
}

/* ---- Model Exchange functions: present so the library links as FMI 3.0, but CS only ---- */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    return notSupported((ModelInstance *)c, "fmi3EnterContinuousTimeMode");
}
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    return notSupported((ModelInstance *)c, "fmi3CompletedIntegratorStep");
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time) {
    (void)time;
    return notSupported((ModelInstance *)c, "fmi3SetTime");
}
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    return notSupported((ModelInstance *)c, "fmi3SetContinuousStates");
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nContinuousStates) {
    (void)derivatives;
    (void)nContinuousStates;
    return notSupported((ModelInstance *)c, "fmi3GetContinuousStateDerivatives");
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators;
    (void)nEventIndicators;
    return notSupported((ModelInstance *)c, "fmi3GetEventIndicators");
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    return notSupported((ModelInstance *)c, "fmi3GetContinuousStates");
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nContinuousStates) {
    (void)nominals;
    (void)nContinuousStates;
    return notSupported((ModelInstance *)c, "fmi3GetNominalsOfContinuousStates");
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return notSupported((ModelInstance *)c, "fmi3GetNumberOfEventIndicators");
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return notSupported((ModelInstance *)c, "fmi3GetNumberOfContinuousStates");
}

/* ---- Co-Simulation ---- */
fmi3Status fmi3EnterStepMode(fmi3Instance c) {
    return notSupported((ModelInstance *)c, "fmi3EnterStepMode"); /* reached only from Event Mode */
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues) {
    (void)vr;
    (void)nvr;
    (void)orders;
    (void)values;
    (void)nValues;
    return notSupported((ModelInstance *)c, "fmi3GetOutputDerivatives");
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
        return fail(comp, fmi3Error);
    }
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = modelTime(comp);
    if (notFinite(comp, "currentCommunicationPoint", currentCommunicationPoint)) return fmi3Error;
    if (notFinite(comp, "communicationStepSize", communicationStepSize)) return fmi3Error;
    if (!(communicationStepSize > 0.0)) {
        logMessage(comp, Error, "logStatusError", "communicationStepSize must be > 0, got %.17g",
                   communicationStepSize);
        return fail(comp, fmi3Error);
    }
    status = failHook(comp, doModelStep(comp, currentCommunicationPoint, communicationStepSize));
    *lastSuccessfulTime = modelTime(comp); /* unchanged when the step was refused */
    return status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    return notSupported((ModelInstance *)c, "fmi3ActivateModelPartition");
}
