/* The interface between the FMI boilerplate (fmi2_cosim.c for FMI 2.0, fmi3_cosim.c for FMI 3.0, and
 * cosim_common.c, which both share) and one model (model.c). It names no FMI type: the same model.c
 * compiles for either version.
 * A model folder provides config.h (MODEL_IDENTIFIER, MODEL_GUID, MODEL_INSTANTIATION_TOKEN, the
 * ValueReference enum, vr_time and the ModelData struct) and implements the hooks declared below.
 * Written after modelica/Reference-FMUs. */
#ifndef QUADCOSIM_MODEL_H
#define QUADCOSIM_MODEL_H

#include <stdbool.h>
#include <stddef.h>

#include "config.h"

/* The status of a hook; the numbers equal fmi2Status and fmi3Status (OK 0 ... Fatal 4). */
typedef enum { OK, Warning, Discard, Error, Fatal } Status;

/* A value reference as the importer passes it (fmi2ValueReference, fmi3ValueReference: 32-bit
 * unsigned), possibly one the model does not have. */
typedef unsigned int VariableReference;

/* The life-cycle state. ModelStateStepComplete is FMI 2.0's "StepComplete" and FMI 3.0's "Step Mode";
 * modelStateName() gives the version's name. */
typedef enum {
    ModelStateInstantiated,
    ModelStateInitializationMode,
    ModelStateStepComplete,
    ModelStateTerminated,
    ModelStateError
} ModelState;

/* What the model sees of an instance. Each boilerplate embeds it as the first member of its own
 * instance struct, next to the importer's callbacks. */
typedef struct {
    char *instanceName;
    bool loggingOn;
    ModelState state;
    double startTime;
    ModelData data;
} ModelInstance;

/* Log through the importer's logger. Errors are always logged; other statuses only when logging is on.
 * Implemented by the boilerplate (cosim_common.c). */
void logMessage(ModelInstance *comp, Status status, const char *category, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* The name of a state as the log messages give it ("Instantiated", "StepComplete", ...). */
const char *modelStateName(ModelState state);

/* The FMI function that sets Float64 values ("fmi2SetReal", "fmi3SetFloat64"), for messages. */
extern const char setFloat64Function[];

/* Model hooks. Each returns a status and logs the reason of any error. */
void setStartValues(ModelInstance *comp);
Status initializeModel(ModelInstance *comp);   /* validate parameters, set the initial state */
Status getFloat64(ModelInstance *comp, VariableReference vr, double *value);
Status setFloat64(ModelInstance *comp, VariableReference vr, double value);
Status doModelStep(ModelInstance *comp, double currentTime, double stepSize);
double modelTime(const ModelInstance *comp);

#endif
