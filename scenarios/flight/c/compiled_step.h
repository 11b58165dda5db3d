/* The compiled step's shared declarations (compiled_step.c, timed_step.c): the flight the
 * Python side mirrors field for field (scenarios/flight/compiled_types.py), the stop reasons
 * and record columns; the controllers' structures and functions are
 * controller/c/compiled_controllers.h's. */
#ifndef QUADCOSIM_COMPILED_STEP_H
#define QUADCOSIM_COMPILED_STEP_H

#include <stddef.h>
#include <stdint.h>

#include "../../../controller/c/compiled_controllers.h"

/* Why a chunk stopped (compiled_types.py STOP_*) */
enum {
    STOP_DONE = 0, STOP_DIVERGED = 1, STOP_FMI = 2, STOP_PYTHON = 3, STOP_TERMINATED = 4,
    STOP_SOLVE = 5
};
/* The record's columns (compiled_types.py RECORD_COLUMNS, FlightRecord's fields in order) */
enum {
    COL_TIME, COL_POSITION, COL_VELOCITY, COL_EULER, COL_RATES, COL_REFERENCE, COL_REF_VELOCITY,
    COL_THRUST_TORQUE, COL_ROTORS, COL_WIND, COL_ALPHA, COL_TRIGGERED, COL_SOLVE_MS,
    COL_CONTROLLER_MS, COL_RESPONSE_MS, COL_GAINS, COLUMNS
};

typedef void (*AnyFunction)(void);
typedef int (*Fmi2Set)(void *, const uint32_t *, size_t, const double *);
typedef int (*Fmi2DoStep)(void *, double, double, int);
typedef int (*Fmi2Get)(void *, const uint32_t *, size_t, double *);
typedef int (*Fmi3Set)(void *, const uint32_t *, size_t, const double *, size_t);
typedef int (*Fmi3DoStep)(void *, double, double, _Bool, _Bool *, _Bool *, _Bool *, double *);
typedef int (*Fmi3Get)(void *, const uint32_t *, size_t, double *, size_t);

/* One flight: the plant's instance and step functions, the tables, the record, and how far
 * the last chunk got */
typedef struct {
    void *component;
    AnyFunction set_real, do_step, get_real; /* the FMU's own, from the library fmpy loaded */
    int64_t fmi3;
    const uint32_t *input_refs, *output_refs;
    int64_t n_inputs, n_outputs;
    double *inputs, *outputs;
    int64_t state_index[4];
    double start_time_s, step_s;
    int64_t plant_steps;
    Reference reference; /* its fields flat in compiled_types.py's Flight: the same layout */
    const double *wind;
    double bound_sq_m2, response_ms;
    double *table; /* the record's float table, (steps, width), row k step k */
    int64_t width, offset[COLUMNS]; /* where each float field starts in a row */
    unsigned char *triggered; /* the record's mpc_triggered */
    int64_t completed_steps, stop, failed_function, fmi_status;
} Flight;

/* compiled_step.c: `steps` plant steps with rotors and wind held (the outputs read if `read`);
 * 0, or the failed FMI function (1 set, 2 do step, 3 get; 4 terminated) */
int plant_step(Flight *f, const double *rotors, const double *wind, int64_t steps, int read);
void state_of(const Flight *f, double *state);
int step_flown(Flight *f, int64_t k, int failed);
int64_t now_ns(void); /* the desktop's monotonic clock [ns] */

#endif
