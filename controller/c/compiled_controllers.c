/* The compiled controllers (docs/architecture.md): the pid controller, the MPC channel's
 * trigger and blend of the parallel one, the attitude loop and the mixer, each function in
 * double precision with the same operations in the same order as its Python twin (named above
 * it), so that a flight flies bit for bit alike. One source, compiled into the in-process
 * compiled step (scenarios/flight/compiled_library.py, with c/compiled_step.c) and into the
 * controller process's library (controller/controller_library.py). */
#include <math.h>

#include "compiled_controllers.h"

#define PI 3.141592653589793

static double min2(double a, double b) { return b < a ? b : a; } /* Python's min(a, b) */
static double max2(double a, double b) { return b > a ? b : a; } /* Python's max(a, b) */

/* CPython's math.hypot of two floats (mathmodule.c vector_norm): correctly rounded */
static double py_hypot(double a, double b) {
    double x = fabs(a), y = fabs(b), max = x > y ? x : y;
    if (isinf(x) || isinf(y)) {
        return INFINITY;
    }
    if (isnan(x) || isnan(y)) {
        return NAN;
    }
    if (max == 0.0) {
        return max;
    }
    int max_e;
    frexp(max, &max_e);
    if (max_e < -1023) {
        return 2.2250738585072014e-308 * py_hypot(x / 2.2250738585072014e-308,
                                                  y / 2.2250738585072014e-308);
    }
    double scale = ldexp(1.0, -max_e), csum = 1.0, frac1 = 0.0, frac2 = 0.0;
    double vec[2] = {x, y};
    for (int i = 0; i < 2; ++i) {
        double v = vec[i] * scale, hi = v * v, lo = fma(v, v, -hi);
        double sum = csum + hi, err = (csum - sum) + hi;
        csum = sum;
        frac1 += lo;
        frac2 += err;
    }
    double h = sqrt(csum - 1.0 + (frac1 + frac2));
    double hi = -h * h, lo = fma(-h, h, -hi);
    double sum = csum + hi, err = (csum - sum) + hi;
    csum = sum;
    frac1 += lo;
    frac2 += err;
    double rest = csum - 1.0 + (frac1 + frac2);
    h += rest / (2.0 * h);
    return h / scale;
}

/* Python's float % (a float of the sign of the divisor) */
static double py_mod(double x, double y) {
    double mod = fmod(x, y);
    if (mod != 0.0) {
        if ((y < 0.0) != (mod < 0.0)) {
            mod += y;
        }
    } else {
        mod = copysign(0.0, y);
    }
    return mod;
}

/* controller/fuzzy_table.py FuzzyTable._interpolate; 0 for a NaN input (Python raises) */
static int interpolate(const PidParams *c, double e_n, double edot_n, double *out) {
    if (e_n != e_n || edot_n != edot_n) {
        return 0;
    }
    double x = e_n < -1.0 ? -1.0 : (e_n > 1.0 ? 1.0 : e_n);
    double y = edot_n < -1.0 ? -1.0 : (edot_n > 1.0 ? 1.0 : edot_n);
    const double *nodes = c->nodes;
    double per_unit = (double)c->buckets_per_unit;
    int64_t i = c->bucket_cell[(int64_t)((x + 1.0) * per_unit)];
    if (x > nodes[i + 1]) {
        ++i;
    }
    int64_t j = c->bucket_cell[(int64_t)((y + 1.0) * per_unit)];
    if (y > nodes[j + 1]) {
        ++j;
    }
    double fx = (x - nodes[i]) * c->inv_width[i], fy = (y - nodes[j]) * c->inv_width[j];
    int64_t m = c->cells_per_interval, p = i % m, q = j % m;
    int64_t d = p - q, s = p + q - (m - 1);
    int anti = (d < 0 ? -d : d) > (s < 0 ? -s : s);
    int first = anti ? (fx + fy <= 1.0) : (fx >= fy);
    int64_t n = c->n_nodes;
    for (int k = 0; k < 4; ++k) {
        const double *v = &c->values[(k * n + i) * n + j];
        double v00 = v[0], v01 = v[1], v10 = v[n], v11 = v[n + 1], a, b, cc;
        if (anti) {
            a = first ? v00 : v10 + v01 - v11;
            b = first ? v10 - v00 : v11 - v01;
            cc = first ? v01 - v00 : v11 - v10;
        } else {
            a = v00;
            b = first ? v10 - v00 : v11 - v01;
            cc = first ? v11 - v10 : v01 - v00;
        }
        out[k] = a + b * fx + cc * fy;
    }
    return 1;
}

/* controller/position_loop.py PositionLoop.acceleration (with FuzzyTable.lookup_step and
 * controller/pid.py Pid.update); 0 where Python raises (a NaN fuzzy input) */
static int position_acceleration(const PidParams *c, PidState *s, const double *position,
                                 const double *velocity, const double *ref_p, const double *ref_v,
                                 const double *ref_a, double dt_s, double *accel) {
    double e[3], rate[3];
    for (int i = 0; i < 3; ++i) {
        e[i] = ref_p[i] - position[i];
        rate[i] = ref_v[i] - velocity[i];
    }
    double norm = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    if (c->fuzzy) {
        double out[3][4], gains[4];
        for (int i = 0; i < 3; ++i) {
            if (!interpolate(c, e[i] * c->inv_error_scale, rate[i] * c->inv_rate_scale, out[i])) {
                return 0;
            }
        }
        double alpha = NAN;
        if (c->fusion_weight) {
            double norm_rate =
                norm > 0.0 ? (e[0] * rate[0] + e[1] * rate[1] + e[2] * rate[2]) / norm : 0.0;
            if (!interpolate(c, norm * c->inv_error_scale, norm_rate * c->inv_rate_scale, gains)) {
                return 0;
            }
            alpha = gains[3];
        }
        for (int i = 0; i < 3; ++i) {
            s->kp[i] = s->k0[0] + out[i][0];
            s->ki[i] = s->k0[1] + out[i][1];
            s->kd[i] = s->k0[2] + out[i][2];
        }
        s->alpha = alpha;
    }
    for (int i = 0; i < 3; ++i) {
        s->last_error[i] = e[i];
        s->last_error_rate[i] = rate[i];
    }
    s->error_norm_m = norm;
    for (int i = 0; i < 3; ++i) {
        double limit = c->output_limit[i], i_gain = s->ki[i], stored = s->integral[i];
        double candidate = stored + e[i] * dt_s;
        if (i_gain > 0.0) {
            double bound = c->integral_limit[i] / i_gain;
            candidate = candidate < -bound ? -bound : (candidate > bound ? bound : candidate);
        }
        double unclamped = s->kp[i] * e[i] + i_gain * candidate + s->kd[i] * rate[i];
        int saturated = unclamped > limit || unclamped < -limit;
        if (!(saturated && (unclamped > 0.0) == (e[i] > 0.0) && e[i] != 0.0)) {
            stored = candidate;
        }
        s->integral[i] = stored;
        double value = s->kp[i] * e[i] + i_gain * stored + s->kd[i] * rate[i];
        accel[i] = value < -limit ? -limit : (value > limit ? limit : value);
        if (c->acceleration_feedforward) {
            accel[i] = accel[i] + ref_a[i];
        }
    }
    return 1;
}

/* controller/attitude.py thrust_and_attitude: out = U1, roll, pitch */
static void thrust_and_attitude(const PidParams *c, const double *accel, double yaw,
                                const double *euler, double *out) {
    double m = c->mass_kg, g = c->gravity_m_s2;
    double tx = m * accel[0], ty = m * accel[1], tz = m * (accel[2] + g);
    double min_tz = c->min_thrust_fraction * m * g;
    if (tz < min_tz) {
        tz = min_tz;
    }
    double horizontal = py_hypot(tx, ty), limit = tz * tan(c->max_tilt_rad);
    if (horizontal > limit) {
        tx = tx * limit / horizontal;
        ty = ty * limit / horizontal;
    }
    double cpsi = cos(yaw), spsi = sin(yaw);
    double norm = sqrt(tx * tx + ty * ty + tz * tz);
    double sin_roll = (tx * spsi - ty * cpsi) / norm;
    sin_roll = sin_roll < 1.0 ? sin_roll : 1.0;
    out[1] = asin(sin_roll > -1.0 ? sin_roll : -1.0);
    out[2] = atan2(tx * cpsi + ty * spsi, tz);
    double cphi = cos(euler[0]), sphi = sin(euler[0]), cth = cos(euler[1]), sth = sin(euler[1]);
    double cpn = cos(euler[2]), spn = sin(euler[2]);
    double thrust = tx * (cphi * sth * cpn + sphi * spn) + ty * (cphi * sth * spn - sphi * cpn) +
                    tz * (cphi * cth);
    out[0] = thrust > 0.0 ? thrust : 0.0;
}

/* controller/pid_controller.py PidController._attitude_feedforward: rates_ff, accel_ff */
static void attitude_feedforward(const PidParams *c, const Reference *ref, int64_t k, double *rates,
                                 double *accels) {
    rates[0] = rates[1] = accels[0] = accels[1] = accels[2] = 0.0;
    rates[2] = ref->ref_yaw_rate[k];
    if (!c->attitude_feedforward || ref->preview_rows < 3) {
        return;
    }
    const double *a0 = &ref->ref_acceleration[3 * k], *a1 = a0 + 3, *a2 = a0 + 6;
    double ts = c->control_period_s, g = c->gravity_m_s2, two_ts = 2.0 * ts, ts_sq = ts * ts;
    double jerk_x = (-3.0 * a0[0] + 4.0 * a1[0] - a2[0]) / two_ts;
    double jerk_y = (-3.0 * a0[1] + 4.0 * a1[1] - a2[1]) / two_ts;
    double snap_x = (a0[0] - 2.0 * a1[0] + a2[0]) / ts_sq;
    double snap_y = (a0[1] - 2.0 * a1[1] + a2[1]) / ts_sq;
    rates[0] = -jerk_y / g;
    rates[1] = jerk_x / g;
    accels[0] = -snap_y / g;
    accels[1] = snap_x / g;
}

/* controller/attitude.py AttitudeLoop.torques (controller/linear_model.py euler_rates) */
static void attitude_torques(const PidParams *c, const double *desired, const double *euler,
                             const double *body_rates, const double *rates_ff,
                             const double *accel_ff, double *torques) {
    double phi = euler[0], theta = euler[1], p = body_rates[0], q = body_rates[1];
    double r = body_rates[2], sphi = sin(phi), cphi = cos(phi), q_sin_r_cos = q * sphi + r * cphi;
    double euler_dot[3] = {p + q_sin_r_cos * tan(theta), q * cphi - r * sphi,
                           q_sin_r_cos / cos(theta)};
    for (int i = 0; i < 3; ++i) {
        double error = desired[i] - euler[i];
        if (i == 2) {
            error = py_mod(error + PI, 2.0 * PI) - PI;
        }
        torques[i] = c->inertia[i] * (c->attitude_kp[i] * error +
                                      c->attitude_kd[i] * (rates_ff[i] - euler_dot[i]) +
                                      accel_ff[i]);
    }
}

/* controller/mixer.py Mixer.rotor_thrusts; 1 where it saturated (Mixer.last_saturated) */
int mix(const PidParams *c, const double *u, double *f) {
    double l = c->arm_length_m, k_m = c->torque_coeff_m, f_max = c->max_rotor_thrust_n;
    double quarter = u[0] / 4.0, roll = u[1] / l, pitch = u[2] / l, yaw = u[3] / k_m;
    f[0] = quarter + yaw / 4.0 - pitch / 2.0;
    f[1] = quarter - yaw / 4.0 + roll / 2.0;
    f[2] = quarter + yaw / 4.0 + pitch / 2.0;
    f[3] = quarter - yaw / 4.0 - roll / 2.0;
    if (min2(min2(min2(f[0], f[1]), f[2]), f[3]) >= 0.0 &&
        max2(max2(max2(f[0], f[1]), f[2]), f[3]) <= f_max) {
        return 0;
    }
    double total = min2(max2(u[0], 0.0), 4.0 * f_max);
    quarter = total / 4.0;
    double margin = min2(quarter, f_max - quarter);
    roll = min2(max2(u[1] / l, -(2.0 * margin)), 2.0 * margin);
    pitch = min2(max2(u[2] / l, -(2.0 * margin)), 2.0 * margin);
    double room_13_up = f_max - quarter - fabs(pitch) / 2.0;
    double room_13_down = quarter - fabs(pitch) / 2.0;
    double room_24_up = f_max - quarter - fabs(roll) / 2.0;
    double room_24_down = quarter - fabs(roll) / 2.0;
    double c_high = 4.0 * min2(room_13_up, room_24_down);
    double c_low = -4.0 * min2(room_13_down, room_24_up);
    yaw = min2(max2(u[3] / k_m, c_low), c_high);
    f[0] = quarter + yaw / 4.0 - pitch / 2.0;
    f[2] = quarter + yaw / 4.0 + pitch / 2.0;
    f[1] = quarter - yaw / 4.0 + roll / 2.0;
    f[3] = quarter - yaw / 4.0 - roll / 2.0;
    return 1;
}

/* controller/pid_controller.py PidController.attitude_setpoint at time t_s of step k (the
 * position task): thrust U1, desired roll, pitch, yaw, the feed-forward Euler rates and
 * accelerations into sp[SETPOINT_VALUES]; 0 where Python raises (nothing changed then) */
int pid_setpoint(const PidParams *c, PidState *s, const Reference *ref, int64_t k, double t_s,
                 const double *state, double *sp) {
    double dt = s->last_s != s->last_s ? c->control_period_s : t_s - s->last_s;
    if (!(dt > 0.0)) {
        return 0;
    }
    double accel[3], setpoint[3];
    if (!position_acceleration(c, s, state, state + 3, &ref->ref_position[3 * k],
                               &ref->ref_velocity[3 * k], &ref->ref_acceleration[3 * k], dt, accel)) {
        return 0;
    }
    s->last_s = t_s;
    double yaw = ref->ref_yaw[k];
    thrust_and_attitude(c, accel, yaw, state + 6, setpoint);
    attitude_feedforward(c, ref, k, &sp[4], &sp[7]);
    sp[0] = setpoint[0];
    sp[1] = setpoint[1];
    sp[2] = setpoint[2];
    sp[3] = yaw;
    return 1;
}

/* controller/pid_controller.py PidController.setpoint_torques (the attitude task): U1 and the
 * torques tracking setpoint sp from `state`, into u */
void pid_setpoint_torques(const PidParams *c, const double *sp, const double *state, double *u) {
    double torques[3];
    attitude_torques(c, &sp[1], state + 6, state + 9, &sp[4], &sp[7], torques);
    u[0] = sp[0];
    u[1] = torques[0];
    u[2] = torques[1];
    u[3] = torques[2];
}

/* controller/pid_controller.py PidController.thrust_torque at time t_s of step k: U1..U4 into
 * u; 0 where Python raises (nothing changed then) */
int pid_thrust_torque(const PidParams *c, PidState *s, const Reference *ref, int64_t k, double t_s,
                      const double *state, double *u) {
    double sp[SETPOINT_VALUES];
    if (!pid_setpoint(c, s, ref, k, t_s, state, sp)) {
        return 0;
    }
    pid_setpoint_torques(c, sp, state, u);
    return 1;
}

/* controller/parallel.py ParallelController.update (EventTrigger.should_solve and replay,
 * MpcChannel.note_applied, blend): U1..U4 into u, 1; where the trigger fires, with
 * defer_solves the PID channel's part kept in p and 2 (Python solves), else 0; 0 where Python
 * raises. Nothing is changed where it returns 0. */
int parallel_thrust_torque(const PidParams *c, PidState *s, MpcChannelState *p,
                                  const Reference *ref, int64_t k, double t_s, const double *state,
                                  double *u) {
    const double *r = &ref->ref_position[3 * k];
    double ex = r[0] - state[0], ey = r[1] - state[1], ez = r[2] - state[2];
    double error_norm_m = sqrt(ex * ex + ey * ey + ez * ez);
    int solve = !p->has_plan || p->age_steps >= p->control_horizon ||
                error_norm_m > p->delta_m + p->sigma * p->error_at_solve_m;
    if (solve && !p->defer_solves) {
        return 0;
    }
    double u_pid[4];
    if (!pid_thrust_torque(c, s, ref, k, t_s, state, u_pid)) {
        return 0;
    }
    if (solve) {
        p->steps += 1;
        for (int i = 0; i < 4; ++i) {
            p->pending_u_pid[i] = u_pid[i];
        }
        p->pending_alpha = s->alpha;
        p->pending_error_m = error_norm_m;
        return 2;
    }
    p->steps += 1;
    p->last_row = p->age_steps;
    const double *u_mpc = &p->plan_inputs[4 * p->age_steps];
    p->age_steps += 1;
    double alpha = s->alpha, keep = 1.0 - alpha;
    for (int i = 0; i < 4; ++i) {
        u[i] = alpha * u_mpc[i] + keep * u_pid[i];
    }
    return 1;
}

/* U1..U4 of a step whose QP Python solved, from the plan's first input u_mpc: the parallel
 * controller's blend with the PID channel kept (controller/parallel.py blend); the pure MPC's
 * input as it is (controller/mpc_controller.py MpcController.update); the cascade's thrust
 * and, from its roll, pitch and yaw, the attitude loop's torques (controller/cascade.py
 * CascadeController.update) */
void finish_solved_step(const PidParams *c, const MpcChannelState *p, const double *state,
                               const double *u_mpc, double *u) {
    if (p->kind == KIND_PARALLEL) {
        double alpha = p->pending_alpha, keep = 1.0 - alpha;
        for (int i = 0; i < 4; ++i) {
            u[i] = alpha * u_mpc[i] + keep * p->pending_u_pid[i];
        }
    } else if (p->kind == KIND_MPC) {
        for (int i = 0; i < 4; ++i) {
            u[i] = u_mpc[i];
        }
    } else {
        double zero[3] = {0.0, 0.0, 0.0}, torques[3];
        attitude_torques(c, &u_mpc[1], state + 6, state + 9, zero, zero, torques);
        u[0] = u_mpc[0];
        u[1] = torques[0];
        u[2] = torques[1];
        u[3] = torques[2];
    }
}


/* One controller step (pid, or parallel p) and its mixer, state kept in s (and p) between
 * calls: the step-by-step check against Python, and the controller process's step
 * (controller/compiled_twins.py). `state` the 12 values of a VehicleState, the reference rows
 * at ref (row 0 the step's); writes U1..U4 and f1..f4 and returns 1; 2 where the parallel
 * controller's trigger fires with defer_solves (its PID channel's part kept in p); 0 where
 * Python raises, or (without defer_solves) its trigger fires: nothing changed then. */
EXPORT int controller_update(const PidParams *c, PidState *s, MpcChannelState *p,
                             const Reference *ref, double t_s, const double *state, double *u,
                             double *rotors) {
    int ok = p == NULL ? pid_thrust_torque(c, s, ref, 0, t_s, state, u)
                       : parallel_thrust_torque(c, s, p, ref, 0, t_s, state, u);
    if (ok == 1) {
        mix(c, u, rotors);
    }
    return ok;
}
