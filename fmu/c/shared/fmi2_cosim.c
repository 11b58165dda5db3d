/* FMI 2.0 Co-Simulation boilerplate: argument and state checks, then calls into the model hooks of
 * model.h. Nothing here knows the physics; a model never rewrites this file. Its FMI 3.0 twin is
 * fmi3_cosim.c. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

#define MESSAGE_CAPACITY 1024
#define STATE_LIST_CAPACITY 128

/* Every entry point checks its instance before touching it:
 * - a NULL instance returns fmi2Error (there is no logger to tell);
 * - a call in a state that does not allow it, or with an argument out of range, logs why, names the
 *   function or the argument, moves the instance to ModelStateError and returns fmi2Error. From
 *   there only fmi2GetReal, fmi2GetRealStatus, fmi2SetDebugLogging, fmi2Terminate, fmi2Reset and
 *   fmi2FreeInstance are allowed; fmi2Reset starts over.
 * All state lives in the instance: several instances in one process are independent. */

#define MASK(s) (1u << (s))
#define ANY_STATE (MASK(ModelStateInstantiated) | MASK(ModelStateInitializationMode) | \
                   MASK(ModelStateStepComplete) | MASK(ModelStateTerminated) | MASK(ModelStateError))
#define SETUP_STATES (MASK(ModelStateInstantiated) | MASK(ModelStateInitializationMode))

static const char *const stateNames[] = {
    [ModelStateInstantiated] = "Instantiated", [ModelStateInitializationMode] = "InitializationMode",
    [ModelStateStepComplete] = "StepComplete", [ModelStateTerminated] = "Terminated",
    [ModelStateError] = "Error"};
#define N_MODEL_STATES ((int)(sizeof(stateNames) / sizeof(stateNames[0])))

const char setFloat64Function[] = "fmi2SetReal";

/* An FMI 2.0 instance: what the model sees, then the importer's callbacks. The model's part comes
 * first, so a ModelInstance pointer is a pointer to its Instance. */
typedef struct {
    ModelInstance model;
    const fmi2CallbackFunctions *functions;
} Instance;

static const fmi2CallbackFunctions *callbacksOf(const ModelInstance *comp) {
    return ((const Instance *)comp)->functions;
}

const char *modelStateName(ModelState state) {
    return (int)state >= 0 && (int)state < N_MODEL_STATES ? stateNames[state] : "unknown";
}

/* Hand a finished text to the importer's logger. The logger's message argument is a printf format;
 * it gets the text with every '%' doubled and no further arguments. A logger that formats
 * (vsnprintf) reads the text; one that cannot (a ctypes callback takes no variadic arguments)
 * reads it with "%%" for "%", and needs no global formatting proxy such as fmpy's. */
static void sendLog(const fmi2CallbackFunctions *functions, fmi2String instanceName, fmi2Status status,
                    fmi2String category, const char *text) {
    char escaped[2 * MESSAGE_CAPACITY];
    size_t i, j = 0;
    for (i = 0; text[i] != '\0' && j + 2 < sizeof(escaped); i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    functions->logger(functions->componentEnvironment, instanceName, status, category, escaped);
}

void logMessage(ModelInstance *comp, Status status, const char *category, const char *format, ...) {
    char message[MESSAGE_CAPACITY];
    va_list args;
    if (comp == NULL || callbacksOf(comp) == NULL || callbacksOf(comp)->logger == NULL) return;
    if (!comp->loggingOn && status < Error) return;
    va_start(args, format);
    vsnprintf(message, sizeof(message), format, args);
    va_end(args);
    sendLog(callbacksOf(comp), comp->instanceName, (fmi2Status)status, category, message);
}

static fmi2Status fail(ModelInstance *comp, fmi2Status status) {
    if (comp != NULL && status >= fmi2Error) comp->state = ModelStateError;
    return status;
}

/* A hook's status as FMI 2.0's (the numbers are equal), the instance in ModelStateError on an error. */
static fmi2Status failHook(ModelInstance *comp, Status status) { return fail(comp, (fmi2Status)status); }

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
    fail(comp, fmi2Error);
    return true;
}

/* True (and the reason logged) when a double argument is NaN or infinite. */
static bool notFinite(ModelInstance *comp, const char *name, double value) {
    if (isfinite(value)) return false;
    logMessage(comp, Error, "logStatusError", "%s must be finite, got %g", name, value);
    fail(comp, fmi2Error);
    return true;
}

/* Get or set of a type the model has none of: zero variables are fine, any other count is an error. */
static fmi2Status noSuchVariable(ModelInstance *comp, const char *function, size_t nvr,
                                 const fmi2ValueReference vr[]) {
    if (invalidState(comp, function, ANY_STATE)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL) {
        logMessage(comp, Error, "logStatusError", "%s: vr is NULL", function);
    } else {
        logMessage(comp, Error, "logStatusError",
                   "%s: the model has no variable of this type, value reference %u", function, (unsigned)vr[0]);
    }
    return fail(comp, fmi2Error);
}

static fmi2Status notSupported(ModelInstance *comp, const char *function) {
    if (comp == NULL) return fmi2Error;
    logMessage(comp, Error, "logStatusError", "%s is not supported by this FMU", function);
    return fail(comp, fmi2Error);
}

/* ---- Inquire version numbers and set debug logging ---- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    ModelInstance *comp = (ModelInstance *)c;
    if (invalidState(comp, "fmi2SetDebugLogging", ANY_STATE)) return fmi2Error;
    if (nCategories > 0 && categories == NULL) {
        logMessage(comp, Error, "logStatusError", "fmi2SetDebugLogging: categories is NULL, nCategories %lu",
                   (unsigned long)nCategories);
        return fail(comp, fmi2Error);
    }
    comp->loggingOn = loggingOn ? true : false;
    return fmi2OK;
}

/* ---- Creation and destruction ---- */
fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *instance;
    ModelInstance *comp;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) return NULL;
    if (instanceName == NULL || instanceName[0] == '\0') instanceName = "instance";
    if (fmuType != fmi2CoSimulation || fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        if (functions->logger != NULL) {
            char message[MESSAGE_CAPACITY];
            if (fmuType != fmi2CoSimulation) {
                snprintf(message, sizeof(message), "fmi2Instantiate: only Co-Simulation is supported, got fmuType %d",
                         (int)fmuType);
            } else {
                snprintf(message, sizeof(message), "fmi2Instantiate: wrong GUID %.200s, expected %s",
                         fmuGUID == NULL ? "(null)" : fmuGUID, MODEL_GUID);
            }
            sendLog(functions, instanceName, fmi2Error, "logStatusError", message);
        }
        return NULL;
    }
    instance = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (instance == NULL) return NULL;
    comp = &instance->model;
    comp->instanceName = (char *)functions->allocateMemory(1 + strlen(instanceName), sizeof(char));
    if (comp->instanceName == NULL) {
        functions->freeMemory(instance);
        return NULL;
    }
    strcpy(comp->instanceName, instanceName);
    instance->functions = functions;
    comp->loggingOn = loggingOn ? true : false;
    comp->state = ModelStateInstantiated;
    comp->startTime = 0.0;
    setStartValues(comp);
    return comp;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return;
    instance->functions->freeMemory(instance->model.instanceName);
    instance->functions->freeMemory(instance);
}

/* ---- Initialisation, termination, reset ---- */
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ModelInstance *comp = (ModelInstance *)c;
    if (invalidState(comp, "fmi2SetupExperiment", MASK(ModelStateInstantiated))) return fmi2Error;
    if (notFinite(comp, "startTime", startTime)) return fmi2Error;
    if (toleranceDefined && !(isfinite(tolerance) && tolerance > 0.0)) {
        logMessage(comp, Error, "logStatusError", "tolerance must be finite and > 0, got %.17g", tolerance);
        return fail(comp, fmi2Error);
    }
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime)) {
        logMessage(comp, Error, "logStatusError", "stopTime must be finite and >= startTime %.17g, got %.17g",
                   startTime, stopTime);
        return fail(comp, fmi2Error);
    }
    comp->startTime = startTime; /* the model steps on its own grid and does not stop at stopTime */
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ModelInstance *comp = (ModelInstance *)c;
    if (invalidState(comp, "fmi2EnterInitializationMode", MASK(ModelStateInstantiated))) return fmi2Error;
    comp->state = ModelStateInitializationMode;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ModelInstance *comp = (ModelInstance *)c;
    Status status;
    if (invalidState(comp, "fmi2ExitInitializationMode", MASK(ModelStateInitializationMode))) return fmi2Error;
    status = initializeModel(comp);
    if (status >= Error) return failHook(comp, status);
    comp->state = ModelStateStepComplete;
    return (fmi2Status)status;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ModelInstance *comp = (ModelInstance *)c;
    if (invalidState(comp, "fmi2Terminate", MASK(ModelStateStepComplete) | MASK(ModelStateError)))
        return fmi2Error;
    comp->state = ModelStateTerminated;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    ModelInstance *comp = (ModelInstance *)c;
    if (invalidState(comp, "fmi2Reset", ANY_STATE)) return fmi2Error;
    comp->state = ModelStateInstantiated;
    comp->startTime = 0.0;
    setStartValues(comp);
    return fmi2OK;
}

/* ---- Getting and setting variable values ---- */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    ModelInstance *comp = (ModelInstance *)c;
    size_t i;
    if (invalidState(comp, "fmi2GetReal", ANY_STATE)) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        logMessage(comp, Error, "logStatusError", "fmi2GetReal: vr or value is NULL");
        return fail(comp, fmi2Error);
    }
    for (i = 0; i < nvr; i++) {
        Status status = getFloat64(comp, vr[i], &value[i]);
        if (status >= Error) return failHook(comp, status);
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    ModelInstance *comp = (ModelInstance *)c;
    size_t i;
    if (invalidState(comp, "fmi2SetReal", SETUP_STATES | MASK(ModelStateStepComplete))) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        logMessage(comp, Error, "logStatusError", "fmi2SetReal: vr or value is NULL");
        return fail(comp, fmi2Error);
    }
    for (i = 0; i < nvr; i++) {
        Status status = setFloat64(comp, vr[i], value[i]);
        if (status >= Error) return failHook(comp, status);
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    (void)value;
    return noSuchVariable((ModelInstance *)c, "fmi2GetInteger", nvr, vr);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)value;
    return noSuchVariable((ModelInstance *)c, "fmi2GetBoolean", nvr, vr);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)value;
    return noSuchVariable((ModelInstance *)c, "fmi2GetString", nvr, vr);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    (void)value;
    return noSuchVariable((ModelInstance *)c, "fmi2SetInteger", nvr, vr);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)value;
    return noSuchVariable((ModelInstance *)c, "fmi2SetBoolean", nvr, vr);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)value;
    return noSuchVariable((ModelInstance *)c, "fmi2SetString", nvr, vr);
}

/* ---- FMU state, directional derivatives: not supported (capability flags say so) ---- */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return notSupported((ModelInstance *)c, "fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return notSupported((ModelInstance *)c, "fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return notSupported((ModelInstance *)c, "fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    (void)size;
    return notSupported((ModelInstance *)c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return notSupported((ModelInstance *)c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return notSupported((ModelInstance *)c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return notSupported((ModelInstance *)c, "fmi2GetDirectionalDerivative");
}

/* ---- Co-Simulation ---- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return notSupported((ModelInstance *)c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return notSupported((ModelInstance *)c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorCurrentPoint) {
    ModelInstance *comp = (ModelInstance *)c;
    (void)noSetFMUStatePriorCurrentPoint;
    if (invalidState(comp, "fmi2DoStep", MASK(ModelStateStepComplete))) return fmi2Error;
    if (notFinite(comp, "currentCommunicationPoint", currentCommunicationPoint)) return fmi2Error;
    if (notFinite(comp, "communicationStepSize", communicationStepSize)) return fmi2Error;
    if (!(communicationStepSize > 0.0)) {
        logMessage(comp, Error, "logStatusError", "communicationStepSize must be > 0, got %.17g",
                   communicationStepSize);
        return fail(comp, fmi2Error);
    }
    return failHook(comp, doModelStep(comp, currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) { return notSupported((ModelInstance *)c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return notSupported((ModelInstance *)c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ModelInstance *comp = (ModelInstance *)c;
    if (invalidState(comp, "fmi2GetRealStatus", ANY_STATE)) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) {
        return notSupported(comp, "fmi2GetRealStatus of a kind other than fmi2LastSuccessfulTime");
    }
    if (value == NULL) {
        logMessage(comp, Error, "logStatusError", "fmi2GetRealStatus: value is NULL");
        return fail(comp, fmi2Error);
    }
    *value = modelTime(comp);
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    return notSupported((ModelInstance *)c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s;
    (void)value;
    return notSupported((ModelInstance *)c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    return notSupported((ModelInstance *)c, "fmi2GetStringStatus");
}

/* ---- Model Exchange functions: present so the library links as FMI 2.0, but CS only ---- */
fmi2Status fmi2EnterEventMode(fmi2Component c) { return notSupported((ModelInstance *)c, "fmi2EnterEventMode"); }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    (void)eventInfo;
    return notSupported((ModelInstance *)c, "fmi2NewDiscreteStates");
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    return notSupported((ModelInstance *)c, "fmi2EnterContinuousTimeMode");
}
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    return notSupported((ModelInstance *)c, "fmi2CompletedIntegratorStep");
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    return notSupported((ModelInstance *)c, "fmi2SetTime");
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x;
    (void)nx;
    return notSupported((ModelInstance *)c, "fmi2SetContinuousStates");
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    (void)derivatives;
    (void)nx;
    return notSupported((ModelInstance *)c, "fmi2GetDerivatives");
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators;
    (void)ni;
    return notSupported((ModelInstance *)c, "fmi2GetEventIndicators");
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x;
    (void)nx;
    return notSupported((ModelInstance *)c, "fmi2GetContinuousStates");
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal;
    (void)nx;
    return notSupported((ModelInstance *)c, "fmi2GetNominalsOfContinuousStates");
}
