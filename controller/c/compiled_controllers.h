/* The compiled controllers' declarations (compiled_controllers.c): the structures the Python
 * side mirrors field for field (controller/compiled_structs.py) and the controllers' functions,
 * which the in-process compiled step (scenarios/flight/c/) and the controller process call. */
#ifndef QUADCOSIM_COMPILED_CONTROLLERS_H
#define QUADCOSIM_COMPILED_CONTROLLERS_H

#include <stddef.h>
#include <stdint.h>

#define EXPORT __attribute__((visibility("default")))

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

/* A step's reference preview: rows of 3 (position, velocity, acceleration) and of 1 (yaw, yaw
 * rate), row k the step's, preview_rows of them */
typedef struct {
    const double *ref_position, *ref_velocity, *ref_acceleration, *ref_yaw, *ref_yaw_rate;
    int64_t preview_rows;
} Reference;

/* compiled_controllers.c: the controllers at step k (their Python twins named there) */
#define SETPOINT_VALUES 10 /* U1, roll, pitch, yaw, 3 feed-forward rates, 3 accelerations */
int mix(const PidParams *c, const double *u, double *f);
int pid_setpoint(const PidParams *c, PidState *s, const Reference *ref, int64_t k, double t_s,
                 const double *state, double *sp);
void pid_setpoint_torques(const PidParams *c, const double *sp, const double *state, double *u);
int pid_thrust_torque(const PidParams *c, PidState *s, const Reference *ref, int64_t k,
                      double t_s, const double *state, double *u);
int parallel_thrust_torque(const PidParams *c, PidState *s, MpcChannelState *p,
                           const Reference *ref, int64_t k, double t_s, const double *state,
                           double *u);
void finish_solved_step(const PidParams *c, const MpcChannelState *p, const double *state,
                        const double *u_mpc, double *u);
int controller_update(const PidParams *c, PidState *s, MpcChannelState *p, const Reference *ref,
                      double t_s, const double *state, double *u, double *rotors);

#endif
