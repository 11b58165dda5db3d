/* What the two FMI boilerplates share (fmi2_cosim.c, fmi3_cosim.c): the life-cycle checks, the
 * experiment and step checks, the refusals, and the log formatting, written once in model.h's terms
 * (Status, ModelInstance, VariableReference). A boilerplate calls these and casts the Status to its
 * version's status type (the numbers are equal); what differs between the versions stays in its own
 * file: the instance struct and the importer's callbacks, instantiation, the Get/Set arrays, the
 * DoStep reports and every exported function's name. */
#ifndef QUADCOSIM_COSIM_COMMON_H
#define QUADCOSIM_COSIM_COMMON_H

#include <stdbool.h>
#include <stddef.h>

#include "model.h"

#define MESSAGE_CAPACITY 1024

#define MASK(s) (1u << (s))
#define ANY_STATE (MASK(ModelStateInstantiated) | MASK(ModelStateInitializationMode) | \
                   MASK(ModelStateStepComplete) | MASK(ModelStateTerminated) | MASK(ModelStateError))
#define SETUP_STATES (MASK(ModelStateInstantiated) | MASK(ModelStateInitializationMode))

/* ---- Provided by each boilerplate ---- */

/* The version's name of ModelStateStepComplete in messages: "StepComplete" (FMI 2.0), "StepMode"
 * (FMI 3.0). */
extern const char stepStateName[];

/* The version's name of the value-reference array argument in messages: "vr" (FMI 2.0),
 * "valueReferences" (FMI 3.0). */
extern const char valueReferencesName[];

/* Hand a finished message to the importer's logger, in the version's convention; nothing when the
 * instance has no logger. */
void sendMessage(ModelInstance *comp, Status status, const char *category, const char *text);

/* ---- Shared: cosim_common.c ---- */

/* status, with the instance moved to ModelStateError when it is Error or worse. */
Status fail(ModelInstance *comp, Status status);

/* True (and the instance in ModelStateError, the reason logged) unless comp is a live instance in
 * one of the `allowed` states (a MASK() set). */
bool invalidState(ModelInstance *comp, const char *function, unsigned allowed);

/* True (and the instance in ModelStateError, the reason logged) when a double argument is NaN or
 * infinite. */
bool notFinite(ModelInstance *comp, const char *name, double value);

/* Get or set of a type the model has none of: zero variables are fine, any other count is an error. */
Status noSuchVariable(ModelInstance *comp, const char *function, size_t nvr, const VariableReference vr[]);

/* A function the FMU does not support: logged and refused (Error; a NULL instance, Error unlogged). */
Status notSupported(ModelInstance *comp, const char *function);

/* SetDebugLogging: allowed in any state; categories may be NULL only when there are none. */
Status setDebugLogging(ModelInstance *comp, const char *function, bool loggingOn, size_t nCategories,
                       const char *const categories[]);

/* Back to Instantiated with the start values, as instantiation leaves an instance. */
void startOver(ModelInstance *comp);

/* The experiment of fmi2SetupExperiment and fmi3EnterInitializationMode: startTime finite, a defined
 * tolerance finite and > 0, a defined stopTime finite and >= startTime; keeps startTime. The caller
 * checks the state first. */
Status setupExperiment(ModelInstance *comp, bool toleranceDefined, double tolerance, double startTime,
                       bool stopTimeDefined, double stopTime);

/* ExitInitializationMode: the model initialises, and the instance enters StepComplete (Step Mode). */
Status exitInitializationMode(ModelInstance *comp, const char *function);

/* Terminate: from StepComplete or Error to Terminated. */
Status terminateInstance(ModelInstance *comp, const char *function);

/* Reset: from any state back to Instantiated with the start values. */
Status resetInstance(ModelInstance *comp, const char *function);

/* One communication step once the caller has checked the state: both times finite, stepSize > 0,
 * then the model's step. */
Status checkedStep(ModelInstance *comp, double currentCommunicationPoint, double communicationStepSize);

#endif
