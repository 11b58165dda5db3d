/* The C twins of the fixed-cost pieces of a controller step (kernels.c); layouts of the
 * recorded inputs. Part of quadcosim (docs/timing.md, "Calibration"). */
#ifndef QUADCOSIM_KERNELS_H
#define QUADCOSIM_KERNELS_H

/* a recorded state: position, velocity (world), ZYX Euler angles, body rates */
enum { STATE_POSITION = 0, STATE_VELOCITY = 3, STATE_EULER = 6, STATE_RATES = 9, STATE_WIDTH = 12 };
/* a preview row: position, velocity, acceleration, yaw, yaw rate */
enum { REF_POSITION = 0, REF_VELOCITY = 3, REF_ACCELERATION = 6, REF_YAW = 9, REF_YAW_RATE = 10,
       REF_WIDTH = 11 };

typedef struct {
    float integral[3];
    float error[3], rate[3];
    float error_norm_m;
} PidState;

typedef struct {
    int has_previous;
    float v[3], z[3], w[3];
    float applied[4];
    float estimate[4];
} ObserverState;

typedef struct {
    int has_plan, age_steps;
    float error_at_solve_m;
} TriggerState;

void position_pid(const float *state, const float *reference, const float *kp, const float *ki,
                  const float *kd, float dt_s, PidState *pid, float *accel);
void fuzzy_lookup(float error_m, float rate_m_s, float *out);
void thrust_attitude(const float *accel, const float *state, const float *rows, float *out);
void attitude_loop(const float *desired, const float *state, float *torques);
int mixer(const float *u, float *f);
void observer_update(const float *state, const float *rotor_thrusts, ObserverState *obs,
                     float *model_disturbance);
void mpc_prepare(const float *state, const float *preview, int rows, float *x0, float *ref);
int trigger_blend(TriggerState *trigger, const PidState *pid, const float *u_mpc,
                  const float *u_pid, float alpha, float *u, float *norm_rate);

#endif
