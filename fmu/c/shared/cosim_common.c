/* The checks and messages both FMI boilerplates share (cosim_common.h): written once, in model.h's
 * terms, so that FMI 2.0 and FMI 3.0 refuse the same calls with the same texts. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>

#include "cosim_common.h"

#define STATE_LIST_CAPACITY 128

static const char *const stateNames[] = {
    [ModelStateInstantiated] = "Instantiated", [ModelStateInitializationMode] = "InitializationMode",
    [ModelStateStepComplete] = stepStateName, [ModelStateTerminated] = "Terminated",
    [ModelStateError] = "Error"};
#define N_MODEL_STATES ((int)(sizeof(stateNames) / sizeof(stateNames[0])))

const char *modelStateName(ModelState state) {
    return (int)state >= 0 && (int)state < N_MODEL_STATES ? stateNames[state] : "unknown";
}

void logMessage(ModelInstance *comp, Status status, const char *category, const char *format, ...) {
    char message[MESSAGE_CAPACITY];
    va_list args;
    if (comp == NULL) return;
    if (!comp->loggingOn && status < Error) return;
    va_start(args, format);
    vsnprintf(message, sizeof(message), format, args);
    va_end(args);
    sendMessage(comp, status, category, message);
}

Status fail(ModelInstance *comp, Status status) {
    if (comp != NULL && status >= Error) comp->state = ModelStateError;
    return status;
}

bool invalidState(ModelInstance *comp, const char *function, unsigned allowed) {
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
    fail(comp, Error);
    return true;
}

bool notFinite(ModelInstance *comp, const char *name, double value) {
    if (isfinite(value)) return false;
    logMessage(comp, Error, "logStatusError", "%s must be finite, got %g", name, value);
    fail(comp, Error);
    return true;
}

Status noSuchVariable(ModelInstance *comp, const char *function, size_t nvr, const VariableReference vr[]) {
    if (invalidState(comp, function, ANY_STATE)) return Error;
    if (nvr == 0) return OK;
    if (vr == NULL) {
        logMessage(comp, Error, "logStatusError", "%s: %s is NULL", function, valueReferencesName);
    } else {
        logMessage(comp, Error, "logStatusError",
                   "%s: the model has no variable of this type, value reference %u", function, (unsigned)vr[0]);
    }
    return fail(comp, Error);
}

Status notSupported(ModelInstance *comp, const char *function) {
    if (comp == NULL) return Error;
    logMessage(comp, Error, "logStatusError", "%s is not supported by this FMU", function);
    return fail(comp, Error);
}

Status setDebugLogging(ModelInstance *comp, const char *function, bool loggingOn, size_t nCategories,
                       const char *const categories[]) {
    if (invalidState(comp, function, ANY_STATE)) return Error;
    if (nCategories > 0 && categories == NULL) {
        logMessage(comp, Error, "logStatusError", "%s: categories is NULL, nCategories %lu", function,
                   (unsigned long)nCategories);
        return fail(comp, Error);
    }
    comp->loggingOn = loggingOn;
    return OK;
}

void startOver(ModelInstance *comp) {
    comp->state = ModelStateInstantiated;
    comp->startTime = 0.0;
    setStartValues(comp);
}

Status setupExperiment(ModelInstance *comp, bool toleranceDefined, double tolerance, double startTime,
                       bool stopTimeDefined, double stopTime) {
    if (notFinite(comp, "startTime", startTime)) return Error;
    if (toleranceDefined && !(isfinite(tolerance) && tolerance > 0.0)) {
        logMessage(comp, Error, "logStatusError", "tolerance must be finite and > 0, got %.17g", tolerance);
        return fail(comp, Error);
    }
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime)) {
        logMessage(comp, Error, "logStatusError", "stopTime must be finite and >= startTime %.17g, got %.17g",
                   startTime, stopTime);
        return fail(comp, Error);
    }
    comp->startTime = startTime; /* the model steps on its own grid and does not stop at stopTime */
    return OK;
}

Status exitInitializationMode(ModelInstance *comp, const char *function) {
    Status status;
    if (invalidState(comp, function, MASK(ModelStateInitializationMode))) return Error;
    status = initializeModel(comp);
    if (status >= Error) return fail(comp, status);
    comp->state = ModelStateStepComplete;
    return status;
}

Status terminateInstance(ModelInstance *comp, const char *function) {
    if (invalidState(comp, function, MASK(ModelStateStepComplete) | MASK(ModelStateError))) return Error;
    comp->state = ModelStateTerminated;
    return OK;
}

Status resetInstance(ModelInstance *comp, const char *function) {
    if (invalidState(comp, function, ANY_STATE)) return Error;
    startOver(comp);
    return OK;
}

Status checkedStep(ModelInstance *comp, double currentCommunicationPoint, double communicationStepSize) {
    if (notFinite(comp, "currentCommunicationPoint", currentCommunicationPoint)) return Error;
    if (notFinite(comp, "communicationStepSize", communicationStepSize)) return Error;
    if (!(communicationStepSize > 0.0)) {
        logMessage(comp, Error, "logStatusError", "communicationStepSize must be > 0, got %.17g",
                   communicationStepSize);
        return fail(comp, Error);
    }
    return fail(comp, doModelStep(comp, currentCommunicationPoint, communicationStepSize));
}
