/* The interface between the FMI 2.0 boilerplate (fmi2_cosim.c) and one model (model.c).
 * A model folder provides config.h (MODEL_IDENTIFIER, MODEL_GUID, the ValueReference enum and the
 * ModelData struct) and implements the hooks declared below. Written after modelica/Reference-FMUs. */
#ifndef QUADCOSIM_MODEL_H
#define QUADCOSIM_MODEL_H

#include <stdbool.h>
#include <stddef.h>

#include "fmi2Functions.h"
#include "config.h"

typedef enum {
    ModelStateInstantiated,
    ModelStateInitializationMode,
    ModelStateStepComplete,
    ModelStateTerminated,
    ModelStateError
} ModelState;

typedef struct {
    const fmi2CallbackFunctions *functions;
    char *instanceName;
    bool loggingOn;
    ModelState state;
    double startTime;
    ModelData data;
} ModelInstance;

/* Log through the importer's logger. Errors are always logged; other statuses only when logging is on. */
void logMessage(ModelInstance *comp, fmi2Status status, const char *category, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* The name of a state as the log messages give it ("Instantiated", "StepComplete", ...). */
const char *modelStateName(ModelState state);

/* Model hooks. Each returns a status and logs the reason of any error. */
void setStartValues(ModelInstance *comp);
fmi2Status initializeModel(ModelInstance *comp);   /* validate parameters, set the initial state */
fmi2Status getFloat64(ModelInstance *comp, fmi2ValueReference vr, double *value);
fmi2Status setFloat64(ModelInstance *comp, fmi2ValueReference vr, double value);
fmi2Status doModelStep(ModelInstance *comp, double currentTime, double stepSize);
double modelTime(const ModelInstance *comp);

#endif
