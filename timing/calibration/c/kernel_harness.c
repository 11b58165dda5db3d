/* The fixed-cost pieces on the emulated board: per recorded step (kernel_points.h) the chain
 * of controller D's PID channel with the offset-free observer, each piece a counted region:
 * fuzzy_lookups (x, y, z), position_pid, thrust_attitude, attitude_loop, trigger_blend
 * (with the blend of the PID channel with itself), fuzzy_lookups (alpha), mixer (twice: the
 * channel's U, then with a roll torque added that saturates it),
 * observer_update, mpc_prepare (KERNEL_ROWS[k] reference rows). One line per region: its
 * name and step (mixer: and 1 when it saturated; mpc_prepare: and its rows); per step a line
 * "outputs K" with the PID channel's U1..U4, the rotor thrusts and the model disturbance as
 * IEEE bits, which the host compares with the Python. Part of quadcosim (docs/timing.md). */
#include "calib.h"
#include "kernels.h"
#include "kernel_points.h"

#define SATURATING_ROLL_NM 4.0f

static void region_line(const char *name, int step) {
    calib_print(name);
    calib_print(" ");
    calib_print_int(step);
    calib_print("\n");
}

static void print_floats(const float *values, int count) {
    for (int i = 0; i < count; ++i) {
        calib_print(" ");
        calib_print_float_bits(values[i]);
    }
}

int main(void) {
    PidState pid = {0};
    ObserverState observer = {0};
    TriggerState trigger = {0};
    observer.estimate[2] = 1.0f; /* NOMINAL: no force, the nominal thrust */
    static float x0[12], ref[KERNEL_MAX_ROWS * 12];
    for (int k = 0; k < KERNEL_STEPS; ++k) {
        const float *state = &KERNEL_STATES[k * STATE_WIDTH];
        const float *rows = &KERNEL_PREVIEW[k * KERNEL_MAX_ROWS * REF_WIDTH];
        float gains[3][4], alpha_out[4] = {0.0f, 0.0f, 0.0f, 0.5f};
        float kp[3], ki[3], kd[3], accel[3], attitude[9];
        float desired[9], torques[3], u_pid[4], u[4], f[4], disturbance[4], norm_rate;
        calib_begin();
        for (int i = 0; i < 3; ++i) {
            fuzzy_lookup(rows[REF_POSITION + i] - state[STATE_POSITION + i],
                         rows[REF_VELOCITY + i] - state[STATE_VELOCITY + i], gains[i]);
        }
        calib_end();
        region_line("fuzzy3", k);
        for (int i = 0; i < 3; ++i) {
            kp[i] = KP0 + gains[i][0];
            ki[i] = KI0 + gains[i][1];
            kd[i] = KD0 + gains[i][2];
        }
        calib_begin();
        position_pid(state, rows, kp, ki, kd, CONTROL_PERIOD_S, &pid, accel);
        calib_end();
        region_line("position_pid", k);
        calib_begin();
        thrust_attitude(accel, state, rows, attitude);
        calib_end();
        region_line("thrust_attitude", k);
        desired[0] = attitude[1];
        desired[1] = attitude[2];
        desired[2] = rows[REF_YAW];
        for (int i = 0; i < 6; ++i) {
            desired[3 + i] = attitude[3 + i];
        }
        calib_begin();
        attitude_loop(desired, state, torques);
        calib_end();
        region_line("attitude_loop", k);
        u_pid[0] = attitude[0];
        u_pid[1] = torques[0];
        u_pid[2] = torques[1];
        u_pid[3] = torques[2];
        calib_begin();
        trigger_blend(&trigger, &pid, u_pid, u_pid, alpha_out[3], u, &norm_rate);
        calib_end();
        region_line("trigger_blend", k);
        calib_begin();
        fuzzy_lookup(pid.error_norm_m, norm_rate, alpha_out);
        calib_end();
        region_line("fuzzy1", k);
        calib_begin();
        int saturated = mixer(u_pid, f);
        calib_end();
        calib_print("mixer ");
        calib_print_int(k);
        calib_print(saturated ? " 1\n" : " 0\n");
        /* and a roll torque no rotor pair can give: the saturating path, on the same thrust */
        float u_saturating[4] = {u_pid[0], u_pid[1] + SATURATING_ROLL_NM, u_pid[2], u_pid[3]};
        float f_saturated[4];
        calib_begin();
        saturated = mixer(u_saturating, f_saturated);
        calib_end();
        calib_print("mixer ");
        calib_print_int(k);
        calib_print(saturated ? " 1\n" : " 0\n");
        calib_begin();
        observer_update(state, f, &observer, disturbance);
        calib_end();
        region_line("observer_update", k);
        calib_begin();
        mpc_prepare(state, rows, KERNEL_ROWS[k], x0, ref);
        calib_end();
        calib_print("mpc_prepare ");
        calib_print_int(k);
        calib_print(" ");
        calib_print_int(KERNEL_ROWS[k]);
        calib_print("\n");
        calib_print("outputs ");
        calib_print_int(k);
        print_floats(u_pid, 4);
        print_floats(f, 4);
        print_floats(disturbance, 4);
        print_floats(&alpha_out[3], 1);
        calib_print("\n");
    }
    return 0;
}
