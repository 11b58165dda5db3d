/* The fixed-cost pieces of a controller step in C, single precision: the same arithmetic as
 * quadcosim's Python (each function names its Python twin), as a flight computer would run it.
 * kernel_points.h (written by quadcosim.timing.calibration) holds the vehicle, the gains, the
 * fuzzy table's node values and the recorded flight inputs. Part of quadcosim
 * (docs/timing.md, "Calibration"). */
#include <math.h>

#include "kernels.h"
#include "kernel_points.h"

#define PI_F 3.14159265358979f

/* controller/position_loop.py PositionLoop.acceleration without its fuzzy call, and
 * controller/pid.py Pid.update over three axes */
void position_pid(const float *state, const float *reference, const float *kp, const float *ki,
                  const float *kd, float dt_s, PidState *pid, float *accel) {
    float error[3], rate[3];
    for (int i = 0; i < 3; ++i) {
        error[i] = reference[REF_POSITION + i] - state[STATE_POSITION + i];
        rate[i] = reference[REF_VELOCITY + i] - state[STATE_VELOCITY + i];
    }
    pid->error_norm_m = sqrtf(error[0] * error[0] + error[1] * error[1] + error[2] * error[2]);
    for (int i = 0; i < 3; ++i) {
        float e = error[i], limit = K_OUTPUT_LIMIT[i];
        float candidate = pid->integral[i] + e * dt_s;
        if (ki[i] > 0.0f) {
            float bound = K_INTEGRAL_LIMIT / ki[i];
            candidate = candidate < -bound ? -bound : (candidate > bound ? bound : candidate);
        }
        float unclamped = kp[i] * e + ki[i] * candidate + kd[i] * rate[i];
        int saturated = unclamped > limit || unclamped < -limit;
        if (!(saturated && (unclamped > 0.0f) == (e > 0.0f) && e != 0.0f)) {
            pid->integral[i] = candidate;
        }
        float value = kp[i] * e + ki[i] * pid->integral[i] + kd[i] * rate[i];
        value = value < -limit ? -limit : (value > limit ? limit : value);
        accel[i] = value + reference[REF_ACCELERATION + i];
        pid->error[i] = e;
        pid->rate[i] = rate[i];
    }
}

/* controller/fuzzy_table.py FuzzyTable._interpolate (the cell's triangle from its nodes) */
void fuzzy_lookup(float error_m, float rate_m_s, float *out) {
    float x = error_m * FUZZY_INV_ERROR_SCALE, y = rate_m_s * FUZZY_INV_RATE_SCALE;
    x = x < -1.0f ? -1.0f : (x > 1.0f ? 1.0f : x);
    y = y < -1.0f ? -1.0f : (y > 1.0f ? 1.0f : y);
    int i = FUZZY_BUCKET_CELL[(int)((x + 1.0f) * FUZZY_BUCKETS_PER_UNIT)];
    if (x > FUZZY_NODES[i + 1]) {
        ++i;
    }
    int j = FUZZY_BUCKET_CELL[(int)((y + 1.0f) * FUZZY_BUCKETS_PER_UNIT)];
    if (y > FUZZY_NODES[j + 1]) {
        ++j;
    }
    float fx = (x - FUZZY_NODES[i]) * FUZZY_INV_WIDTH[i];
    float fy = (y - FUZZY_NODES[j]) * FUZZY_INV_WIDTH[j];
    int p = i % FUZZY_CELLS_PER_INTERVAL, q = j % FUZZY_CELLS_PER_INTERVAL;
    int d = p - q, s = p + q - (FUZZY_CELLS_PER_INTERVAL - 1);
    int anti = (d < 0 ? -d : d) > (s < 0 ? -s : s);
    int first = anti ? (fx + fy <= 1.0f) : (fx >= fy);
    for (int k = 0; k < FUZZY_OUTPUTS; ++k) {
        const float *v = &FUZZY_VALUES[(k * FUZZY_N + i) * FUZZY_N + j];
        float v00 = v[0], v01 = v[1], v10 = v[FUZZY_N], v11 = v[FUZZY_N + 1];
        float a, b, c;
        if (anti) {
            a = first ? v00 : v10 + v01 - v11;
            b = first ? v10 - v00 : v11 - v01;
            c = first ? v01 - v00 : v11 - v10;
        } else {
            a = v00;
            b = first ? v10 - v00 : v11 - v01;
            c = first ? v11 - v10 : v01 - v00;
        }
        out[k] = a + b * fx + c * fy;
    }
}

/* controller/attitude.py thrust_and_attitude, and PidController._attitude_feedforward:
 * out = U1, roll, pitch, the Euler rates and the angular accelerations fed forward */
void thrust_attitude(const float *accel, const float *state, const float *rows, float *out) {
    float tx = MASS_KG * accel[0], ty = MASS_KG * accel[1];
    float tz = MASS_KG * (accel[2] + GRAVITY_M_S2);
    float min_tz = MIN_THRUST_FRACTION * MASS_KG * GRAVITY_M_S2;
    tz = tz < min_tz ? min_tz : tz;
    float horizontal = hypotf(tx, ty), limit = tz * tanf(MAX_TILT_RAD);
    if (horizontal > limit) {
        tx = tx * limit / horizontal;
        ty = ty * limit / horizontal;
    }
    float yaw = rows[REF_YAW], cpsi = cosf(yaw), spsi = sinf(yaw);
    float norm = sqrtf(tx * tx + ty * ty + tz * tz);
    float sin_roll = (tx * spsi - ty * cpsi) / norm;
    sin_roll = sin_roll < 1.0f ? sin_roll : 1.0f;
    out[1] = asinf(sin_roll > -1.0f ? sin_roll : -1.0f);
    out[2] = atan2f(tx * cpsi + ty * spsi, tz);
    float phi = state[STATE_EULER], theta = state[STATE_EULER + 1], psi = state[STATE_EULER + 2];
    float cphi = cosf(phi), sphi = sinf(phi), cth = cosf(theta), sth = sinf(theta);
    float cpn = cosf(psi), spn = sinf(psi);
    float thrust = tx * (cphi * sth * cpn + sphi * spn) + ty * (cphi * sth * spn - sphi * cpn) +
                   tz * (cphi * cth);
    out[0] = thrust > 0.0f ? thrust : 0.0f;
    const float *r0 = rows, *r1 = rows + REF_WIDTH, *r2 = rows + 2 * REF_WIDTH;
    float ax0 = r0[REF_ACCELERATION], ax1 = r1[REF_ACCELERATION], ax2 = r2[REF_ACCELERATION];
    float ay0 = r0[REF_ACCELERATION + 1], ay1 = r1[REF_ACCELERATION + 1];
    float ay2 = r2[REF_ACCELERATION + 1];
    float two_ts = 2.0f * CONTROL_PERIOD_S, ts_sq = CONTROL_PERIOD_S * CONTROL_PERIOD_S;
    float jerk_x = (-3.0f * ax0 + 4.0f * ax1 - ax2) / two_ts;
    float jerk_y = (-3.0f * ay0 + 4.0f * ay1 - ay2) / two_ts;
    float snap_x = (ax0 - 2.0f * ax1 + ax2) / ts_sq, snap_y = (ay0 - 2.0f * ay1 + ay2) / ts_sq;
    out[3] = -jerk_y / GRAVITY_M_S2;
    out[4] = jerk_x / GRAVITY_M_S2;
    out[5] = r0[REF_YAW_RATE];
    out[6] = -snap_y / GRAVITY_M_S2;
    out[7] = snap_x / GRAVITY_M_S2;
    out[8] = 0.0f;
}

/* controller/linear_model.py euler_rates */
static void euler_rates(const float *state, float *rates) {
    float phi = state[STATE_EULER], theta = state[STATE_EULER + 1];
    float p = state[STATE_RATES], q = state[STATE_RATES + 1], r = state[STATE_RATES + 2];
    float sphi = sinf(phi), cphi = cosf(phi), q_sin_r_cos = q * sphi + r * cphi;
    rates[0] = p + q_sin_r_cos * tanf(theta);
    rates[1] = q * cphi - r * sphi;
    rates[2] = q_sin_r_cos / cosf(theta);
}

/* controller/attitude.py AttitudeLoop.torques (with wrap_angle) */
void attitude_loop(const float *desired, const float *state, float *torques) {
    float rates[3];
    euler_rates(state, rates);
    for (int i = 0; i < 3; ++i) {
        float error = desired[i] - state[STATE_EULER + i];
        if (i == 2) {
            float shifted = error + PI_F;
            error = shifted - 2.0f * PI_F * floorf(shifted / (2.0f * PI_F)) - PI_F;
        }
        torques[i] = INERTIA[i] * (ATTITUDE_KP[i] * error +
                                   ATTITUDE_KD[i] * (desired[3 + i] - rates[i]) + desired[6 + i]);
    }
}

static float clip(float value, float bound) {
    return value < -bound ? -bound : (value > bound ? bound : value);
}

/* Python's min() and max() of two floats */
static float min2(float a, float b) { return b < a ? b : a; }
static float max2(float a, float b) { return b > a ? b : a; }

/* controller/mixer.py Mixer.rotor_thrusts; 1 when it saturated */
int mixer(const float *u, float *f) {
    float quarter = u[0] / 4.0f, roll = u[1] / ARM_LENGTH_M, pitch = u[2] / ARM_LENGTH_M;
    float yaw = u[3] / TORQUE_COEFF_M;
    f[0] = quarter + yaw / 4.0f - pitch / 2.0f;
    f[1] = quarter - yaw / 4.0f + roll / 2.0f;
    f[2] = quarter + yaw / 4.0f + pitch / 2.0f;
    f[3] = quarter - yaw / 4.0f - roll / 2.0f;
    float low = min2(min2(f[0], f[1]), min2(f[2], f[3]));
    float high = max2(max2(f[0], f[1]), max2(f[2], f[3]));
    if (low >= 0.0f && high <= MAX_ROTOR_THRUST_N) {
        return 0;
    }
    float total = min2(max2(u[0], 0.0f), 4.0f * MAX_ROTOR_THRUST_N);
    quarter = total / 4.0f;
    float margin = min2(quarter, MAX_ROTOR_THRUST_N - quarter);
    roll = clip(u[1] / ARM_LENGTH_M, 2.0f * margin);
    pitch = clip(u[2] / ARM_LENGTH_M, 2.0f * margin);
    float c_high = 4.0f * min2(MAX_ROTOR_THRUST_N - quarter - fabsf(pitch) / 2.0f,
                                quarter - fabsf(roll) / 2.0f);
    float c_low = -4.0f * min2(quarter - fabsf(pitch) / 2.0f,
                                MAX_ROTOR_THRUST_N - quarter - fabsf(roll) / 2.0f);
    yaw = min2(max2(u[3] / TORQUE_COEFF_M, c_low), c_high);
    f[0] = quarter + yaw / 4.0f - pitch / 2.0f;
    f[2] = quarter + yaw / 4.0f + pitch / 2.0f;
    f[1] = quarter - yaw / 4.0f + roll / 2.0f;
    f[3] = quarter - yaw / 4.0f - roll / 2.0f;
    return 1;
}

/* controller/disturbance_observer.py: DisturbanceObserver.update (its _body_z and
 * measurement), model_disturbance, and the Mixer.thrust_torque of OffsetFreeChannel.applied */
void observer_update(const float *state, const float *rotor_thrusts, ObserverState *obs,
                     float *model_disturbance) {
    float phi = state[STATE_EULER], theta = state[STATE_EULER + 1], psi = state[STATE_EULER + 2];
    float cphi = cosf(phi), sphi = sinf(phi), cth = cosf(theta), sth = sinf(theta);
    float cpsi = cosf(psi), spsi = sinf(psi);
    float z[3] = {cphi * sth * cpsi + sphi * spsi, cphi * sth * spsi - sphi * cpsi, cphi * cth};
    const float *v = &state[STATE_VELOCITY], *w = &state[STATE_RATES];
    if (obs->has_previous) {
        float thrust = 0.5f * obs->applied[0] / MASS_KG, vertical = thrust * (obs->z[2] + z[2]);
        float accel_z = (v[2] - obs->v[2]) / CONTROL_PERIOD_S + GRAVITY_M_S2;
        float scale = obs->estimate[2], horizontal = scale * thrust;
        int measured_scale = vertical >= OBSERVER_MIN_THRUST_FRACTION * GRAVITY_M_S2;
        if (measured_scale) {
            scale = accel_z / vertical;
            horizontal = scale * thrust;
        }
        float gyro = IXX_MINUS_IYY * 0.25f * (obs->w[0] + w[0]) * (obs->w[1] + w[1]);
        float measured[4] = {
            (v[0] - obs->v[0]) / CONTROL_PERIOD_S - horizontal * (obs->z[0] + z[0]),
            (v[1] - obs->v[1]) / CONTROL_PERIOD_S - horizontal * (obs->z[1] + z[1]),
            measured_scale ? scale : obs->estimate[2],
            (w[2] - obs->w[2]) / CONTROL_PERIOD_S - (obs->applied[3] + gyro) / IZZ_KG_M2,
        };
        for (int i = 0; i < 4; ++i) {
            obs->estimate[i] = OBSERVER_KEEP * obs->estimate[i] + OBSERVER_TAKE * measured[i];
        }
    }
    for (int i = 0; i < 3; ++i) {
        obs->v[i] = v[i];
        obs->z[i] = z[i];
        obs->w[i] = w[i];
    }
    obs->has_previous = 1;
    float tx = -obs->estimate[0], ty = -obs->estimate[1], g = GRAVITY_M_S2;
    float norm = sqrtf(tx * tx + ty * ty + g * g);
    model_disturbance[0] = -g * atan2f(tx, g);
    model_disturbance[1] = g * asinf(-ty / norm);
    model_disturbance[2] = g - norm / obs->estimate[2];
    model_disturbance[3] = obs->estimate[3];
    const float *f = rotor_thrusts;
    obs->applied[0] = f[0] + f[1] + f[2] + f[3];
    obs->applied[1] = ARM_LENGTH_M * (f[1] - f[3]);
    obs->applied[2] = ARM_LENGTH_M * (f[2] - f[0]);
    obs->applied[3] = TORQUE_COEFF_M * (f[0] - f[1] + f[2] - f[3]);
}

/* controller/linear_model.py state_vector and reference_states (rows preview rows) */
void mpc_prepare(const float *state, const float *preview, int rows, float *x0, float *ref) {
    float rates[3];
    euler_rates(state, rates);
    for (int i = 0; i < 3; ++i) {
        x0[2 * i] = state[STATE_POSITION + i];
        x0[2 * i + 1] = state[STATE_VELOCITY + i];
        x0[6 + 2 * i] = state[STATE_EULER + i];
        x0[7 + 2 * i] = rates[i];
    }
    for (int k = 0; k < rows; ++k) {
        const float *row = &preview[k * REF_WIDTH];
        float *out = &ref[k * 12];
        for (int i = 0; i < 3; ++i) {
            out[2 * i] = row[REF_POSITION + i];
            out[2 * i + 1] = row[REF_VELOCITY + i];
        }
        out[6] = -row[REF_ACCELERATION + 1] / GRAVITY_M_S2;
        out[8] = row[REF_ACCELERATION] / GRAVITY_M_S2;
        out[10] = row[REF_YAW];
        out[11] = row[REF_YAW_RATE];
    }
    for (int angle = 6; angle <= 8; angle += 2) {
        for (int k = 1; k < rows - 1; ++k) {
            ref[k * 12 + angle + 1] =
                (ref[(k + 1) * 12 + angle] - ref[(k - 1) * 12 + angle]) / (2.0f * CONTROL_PERIOD_S);
        }
        ref[angle + 1] = (ref[12 + angle] - ref[angle]) / CONTROL_PERIOD_S;
        ref[(rows - 1) * 12 + angle + 1] =
            (ref[(rows - 1) * 12 + angle] - ref[(rows - 2) * 12 + angle]) / CONTROL_PERIOD_S;
    }
}

/* controller/event_trigger.py EventTrigger.should_solve, the alpha input of
 * FuzzyTable.lookup_step, and controller/parallel.py's blend */
int trigger_blend(TriggerState *trigger, const PidState *pid, const float *u_mpc,
                  const float *u_pid, float alpha, float *u, float *norm_rate) {
    float e = pid->error_norm_m;
    *norm_rate = e > 0.0f
                     ? (pid->error[0] * pid->rate[0] + pid->error[1] * pid->rate[1] +
                        pid->error[2] * pid->rate[2]) / e
                     : 0.0f;
    int solve = !trigger->has_plan || trigger->age_steps >= CONTROL_HORIZON ||
                e > TRIGGER_DELTA_M + TRIGGER_SIGMA * trigger->error_at_solve_m;
    if (solve) {
        trigger->has_plan = 1;
        trigger->age_steps = 1;
        trigger->error_at_solve_m = e;
    } else {
        trigger->age_steps += 1;
    }
    float keep = 1.0f - alpha;
    for (int i = 0; i < 4; ++i) {
        u[i] = alpha * u_mpc[i] + keep * u_pid[i];
    }
    return solve;
}
