/* FMI 2.0 Co-Simulation boilerplate: argument and state checks, then calls into the model hooks of
 * model.h. Nothing here knows the physics; a model never rewrites this file. Its FMI 3.0 twin is
 * fmi3_cosim.c; the checks and messages both share are in cosim_common.c, and this file holds what
 * is FMI 2.0's own: the instance with the importer's callbacks, the logger's printf convention,
 * fmi2Instantiate, the Real arrays and every exported function. */
#include <stdio.h>
#include <string.h>

#include "cosim_common.h"
#include "fmi2Functions.h"

/* Every entry point checks its instance before touching it:
 * - a NULL instance returns fmi2Error (there is no logger to tell);
 * - a call in a state that does not allow it, or with an argument out of range, logs why, names the
 *   function or the argument, moves the instance to ModelStateError and returns fmi2Error. From
 *   there only fmi2GetReal, fmi2GetRealStatus, fmi2SetDebugLogging, fmi2Terminate, fmi2Reset and
 *   fmi2FreeInstance are allowed; fmi2Reset starts over.
 * All state lives in the instance: several instances in one process are independent. */

const char setFloat64Function[] = "fmi2SetReal";
const char stepStateName[] = "StepComplete";
const char valueReferencesName[] = "vr";

/* An FMI 2.0 instance: what the model sees, then the importer's callbacks. The model's part comes
 * first, so a ModelInstance pointer is a pointer to its Instance. */
typedef struct {
    ModelInstance model;
    const fmi2CallbackFunctions *functions;
} Instance;

/* A shared check's status as FMI 2.0's (the numbers are equal). */
static fmi2Status fmi2(Status status) { return (fmi2Status)status; }

static fmi2Status unsupported(fmi2Component c, const char *function) {
    return fmi2(notSupported((ModelInstance *)c, function));
}

static fmi2Status noVariable(fmi2Component c, const char *function, size_t nvr, const fmi2ValueReference vr[]) {
    return fmi2(noSuchVariable((ModelInstance *)c, function, nvr, vr));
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

void sendMessage(ModelInstance *comp, Status status, const char *category, const char *text) {
    const fmi2CallbackFunctions *functions = ((const Instance *)comp)->functions;
    if (functions == NULL || functions->logger == NULL) return;
    sendLog(functions, comp->instanceName, fmi2(status), category, text);
}

/* ---- Inquire version numbers and set debug logging ---- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    return fmi2(setDebugLogging((ModelInstance *)c, "fmi2SetDebugLogging", loggingOn != fmi2False, nCategories,
                                categories));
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
    startOver(comp);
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
    return fmi2(setupExperiment(comp, toleranceDefined != fmi2False, tolerance, startTime, stopTimeDefined != fmi2False,
                                stopTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ModelInstance *comp = (ModelInstance *)c;
    if (invalidState(comp, "fmi2EnterInitializationMode", MASK(ModelStateInstantiated))) return fmi2Error;
    comp->state = ModelStateInitializationMode;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return fmi2(exitInitializationMode((ModelInstance *)c, "fmi2ExitInitializationMode"));
}

fmi2Status fmi2Terminate(fmi2Component c) { return fmi2(terminateInstance((ModelInstance *)c, "fmi2Terminate")); }

fmi2Status fmi2Reset(fmi2Component c) { return fmi2(resetInstance((ModelInstance *)c, "fmi2Reset")); }

/* ---- Getting and setting variable values ---- */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    ModelInstance *comp = (ModelInstance *)c;
    size_t i;
    if (invalidState(comp, "fmi2GetReal", ANY_STATE)) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        logMessage(comp, Error, "logStatusError", "fmi2GetReal: vr or value is NULL");
        return fmi2(fail(comp, Error));
    }
    for (i = 0; i < nvr; i++) {
        Status status = getFloat64(comp, vr[i], &value[i]);
        if (status >= Error) return fmi2(fail(comp, status));
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    ModelInstance *comp = (ModelInstance *)c;
    size_t i;
    if (invalidState(comp, "fmi2SetReal", SETUP_STATES | MASK(ModelStateStepComplete))) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        logMessage(comp, Error, "logStatusError", "fmi2SetReal: vr or value is NULL");
        return fmi2(fail(comp, Error));
    }
    for (i = 0; i < nvr; i++) {
        Status status = setFloat64(comp, vr[i], value[i]);
        if (status >= Error) return fmi2(fail(comp, status));
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    (void)value;
    return noVariable(c, "fmi2GetInteger", nvr, vr);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)value;
    return noVariable(c, "fmi2GetBoolean", nvr, vr);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)value;
    return noVariable(c, "fmi2GetString", nvr, vr);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    (void)value;
    return noVariable(c, "fmi2SetInteger", nvr, vr);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)value;
    return noVariable(c, "fmi2SetBoolean", nvr, vr);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)value;
    return noVariable(c, "fmi2SetString", nvr, vr);
}

/* ---- FMU state, directional derivatives: not supported (capability flags say so) ---- */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate");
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
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* ---- Co-Simulation ---- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorCurrentPoint) {
    ModelInstance *comp = (ModelInstance *)c;
    (void)noSetFMUStatePriorCurrentPoint;
    if (invalidState(comp, "fmi2DoStep", MASK(ModelStateStepComplete))) return fmi2Error;
    return fmi2(checkedStep(comp, currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ModelInstance *comp = (ModelInstance *)c;
    if (invalidState(comp, "fmi2GetRealStatus", ANY_STATE)) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) {
        return unsupported(c, "fmi2GetRealStatus of a kind other than fmi2LastSuccessfulTime");
    }
    if (value == NULL) {
        logMessage(comp, Error, "logStatusError", "fmi2GetRealStatus: value is NULL");
        return fmi2(fail(comp, Error));
    }
    *value = modelTime(comp);
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}

/* ---- Model Exchange functions: present so the library links as FMI 2.0, but CS only ---- */
fmi2Status fmi2EnterEventMode(fmi2Component c) { return unsupported(c, "fmi2EnterEventMode"); }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    (void)eventInfo;
    return unsupported(c, "fmi2NewDiscreteStates");
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    return unsupported(c, "fmi2EnterContinuousTimeMode");
}
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    return unsupported(c, "fmi2CompletedIntegratorStep");
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    return unsupported(c, "fmi2SetTime");
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x;
    (void)nx;
    return unsupported(c, "fmi2SetContinuousStates");
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    (void)derivatives;
    (void)nx;
    return unsupported(c, "fmi2GetDerivatives");
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators;
    (void)ni;
    return unsupported(c, "fmi2GetEventIndicators");
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x;
    (void)nx;
    return unsupported(c, "fmi2GetContinuousStates");
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal;
    (void)nx;
    return unsupported(c, "fmi2GetNominalsOfContinuousStates");
}
