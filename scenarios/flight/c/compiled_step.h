/* The compiled step's shared declarations (compiled_controllers.c, compiled_step.c): the
 * structures the Python side mirrors field for field (scenarios/flight/compiled_types.py), the
 * stop reasons and record columns, and the controllers' functions the flight loop calls. */
#ifndef QUADCOSIM_COMPILED_STEP_H
#define QUADCOSIM_COMPILED_STEP_H

#include <stddef.h>
#include <stdint.h>

#define EXPORT __attribute__((visibility("default")))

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

/* The pid controller's constants (controller/config.py, vehicle.py, fuzzy_table.c_layout) */
typedef struct {
    double mass_kg, gravity_m_s2, max_tilt_rad, control_period_s, min_thrust_fraction;
    double arm_length_m, torque_coeff_m, max_rotor_thrust_n;
    double inertia[3], attitude_kp[3], attitude_kd[3], integral_limit[3], output_limit[3];
    int64_t acceleration_feedforward, attitude_feedforward, fuzzy, fusion_weight;
    const double *nodes, *inv_width, *values;
    const int64_t *bucket_cell;
    int64_t n_nodes, buckets_per_unit, cells_per_interval;
    double inv_error_scale, inv_rate_scale;
} PidParams;

/* What the pid controller carries from step to step (the Python objects' attributes) */
typedef struct {
    double integral[3], k0[3], kp[3], ki[3], kd[3], last_error[3], last_error_rate[3];
    double error_norm_m, alpha, last_s;
} PidState;

/* Which controller an MpcChannelState is of: the parallel controller (its MPC solved where the
 * trigger fires), the pure MPC, the cascade (both solved every step) */
enum { KIND_PARALLEL = 0, KIND_MPC = 1, KIND_CASCADE = 2 };

/* The MPC channel of the parallel, mpc or cascade controller (`kind`). Parallel
 * (controller/event_trigger.py EventTrigger, controller/mpc_controller.py MpcChannel.last_input):
 * the plan's inputs (rows of 4), its age, the threshold's terms; a step whose trigger fires stops
 * the chunk (STOP_SOLVE) with the PID channel's part done and kept here (pending_*): Python
 * solves the QP with OSQP, and the next call finishes the step with the plan's first input.
 * Without defer_solves such a step is left to Python whole, nothing changed. Mpc and cascade
 * stop so at every step, before anything is computed. */
typedef struct {
    int64_t kind;
    const double *plan_inputs;
    int64_t plan_rows, has_plan, age_steps, control_horizon, steps, last_row, defer_solves;
    double error_at_solve_m, delta_m, sigma;
    double pending_u_pid[4], pending_alpha, pending_error_m;
    int64_t pending_begin_ns;
} MpcChannelState;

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
    const double *ref_position, *ref_velocity, *ref_acceleration, *ref_yaw, *ref_yaw_rate;
    int64_t preview_rows;
    const double *wind;
    double bound_sq_m2, response_ms;
    double *table; /* the record's float table, (steps, width), row k step k */
    int64_t width, offset[COLUMNS]; /* where each float field starts in a row */
    unsigned char *triggered; /* the record's mpc_triggered */
    int64_t completed_steps, stop, failed_function, fmi_status;
} Flight;

/* compiled_controllers.c: the controllers at step k (their Python twins named there) */
#define SETPOINT_VALUES 10 /* U1, roll, pitch, yaw, 3 feed-forward rates, 3 accelerations */
int mix(const PidParams *c, const double *u, double *f);
int pid_setpoint(const PidParams *c, PidState *s, const Flight *f, int64_t k, double t_s,
                 const double *state, double *sp);
void pid_setpoint_torques(const PidParams *c, const double *sp, const double *state, double *u);
int pid_thrust_torque(const PidParams *c, PidState *s, const Flight *f, int64_t k, double t_s,
                      const double *state, double *u);
int parallel_thrust_torque(const PidParams *c, PidState *s, MpcChannelState *p, const Flight *f,
                           int64_t k, double t_s, const double *state, double *u);
void finish_solved_step(const PidParams *c, const MpcChannelState *p, const double *state,
                        const double *u_mpc, double *u);
/* compiled_step.c: `steps` plant steps with rotors and wind held (the outputs read if `read`);
 * 0, or the failed FMI function (1 set, 2 do step, 3 get; 4 terminated) */
int plant_step(Flight *f, const double *rotors, const double *wind, int64_t steps, int read);
void state_of(const Flight *f, double *state);
int step_flown(Flight *f, int64_t k, int failed);
int64_t now_ns(void); /* the desktop's monotonic clock [ns] */

#endif
