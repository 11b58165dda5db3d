/* Quadrotor rigid-body model: Newton-Euler dynamics, unit-quaternion attitude (ZYX Euler angles
 * only as outputs), "+" rotor mixing, per-rotor clamp, optional first-order motor lag, fixed-step
 * RK4. Equations: readme.md. */
#include <math.h>
#include <string.h>

#include "model.h"

#define HOVER_DEFAULT_MASS_KG 1.400
#define DEFAULT_GRAVITY_M_S2 9.810
#define DEFAULT_THRUST_TO_WEIGHT 2.0
#define STEP_TOLERANCE 1e-9 /* relative tolerance for "communication step is a multiple of h" */
#define HALF_PI 1.57079632679489661923
/* Below this cos(theta) the ZYX angles are taken at gimbal lock: phi = 0, psi the combined angle. */
#define GIMBAL_LOCK_COS 1e-6

/* Compile-time check (C99 has no static_assert): a false condition makes a negative array size. */
#define STATIC_ASSERT(condition, name) typedef char static_assert_##name[(condition) ? 1 : -1]

/* The copies below between state, initial-state parameters and outputs rely on equal layouts. */
STATIC_ASSERT(N_STATES == S_ROTOR1 + N_ROTORS, rotor_states_last);
STATIC_ASSERT(vr_vz0 - vr_x0 == S_VZ - S_X && S_X == 0, initial_translation_order);
STATIC_ASSERT(vr_r0 - vr_p0 == S_R - S_P && vr_psi0 - vr_phi0 == 2, initial_rotation_order);
STATIC_ASSERT(vr_vz - vr_x == S_VZ - S_X, output_translation_order);
STATIC_ASSERT(vr_qz - vr_qw == S_QZ - S_QW, output_quaternion_order);
STATIC_ASSERT(vr_r - vr_p == S_R - S_P, output_rate_order);
STATIC_ASSERT(vr_psi - vr_phi == 2 && vr_psi_dot - vr_phi_dot == 2, output_euler_order);

static const char *const variableNames[N_VARIABLES] = {
    "f1", "f2", "f3", "f4", "Fx", "Fy", "Fz",
    "m", "g", "Ixx", "Iyy", "Izz", "l", "k_m", "f_max", "tau_motor", "h_internal",
    "x0", "y0", "z0", "vx0", "vy0", "vz0", "phi0", "theta0", "psi0", "p0", "q0", "r0",
    "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "phi_dot", "theta_dot", "psi_dot",
    "p", "q", "r", "qw", "qx", "qy", "qz", "U1", "U2", "U3", "U4", "ax", "ay", "az"};

static const char *const stateNames[N_STATES] = {
    [S_X] = "x", [S_Y] = "y", [S_Z] = "z", [S_VX] = "vx", [S_VY] = "vy", [S_VZ] = "vz",
    [S_QW] = "qw", [S_QX] = "qx", [S_QY] = "qy", [S_QZ] = "qz", [S_P] = "p", [S_Q] = "q", [S_R] = "r",
    [S_ROTOR1] = "rotor thrust 1", [S_ROTOR2] = "rotor thrust 2", [S_ROTOR3] = "rotor thrust 3",
    [S_ROTOR4] = "rotor thrust 4"};

static double *parameterSlot(ModelData *d, VariableReference vr) {
    switch (vr) {
    case vr_m: return &d->m;
    case vr_g: return &d->g;
    case vr_Ixx: return &d->Ixx;
    case vr_Iyy: return &d->Iyy;
    case vr_Izz: return &d->Izz;
    case vr_l: return &d->l;
    case vr_k_m: return &d->k_m;
    case vr_f_max: return &d->f_max;
    case vr_tau_motor: return &d->tau_motor;
    case vr_h_internal: return &d->h_internal;
    default: break;
    }
    if (vr >= FIRST_INITIAL && vr < FIRST_OUTPUT) return &d->initial[vr - FIRST_INITIAL];
    return NULL;
}

static double clampThrust(double f, double f_max) { return f < 0.0 ? 0.0 : (f > f_max ? f_max : f); }

/* Applied rotor thrusts [N]: the motor states with lag, else the clamped commands. */
static void rotorThrusts(const ModelData *d, const double s[], double f[N_ROTORS]) {
    int i;
    for (i = 0; i < N_ROTORS; i++) {
        f[i] = d->tau_motor > 0.0 ? s[S_ROTOR1 + i] : clampThrust(d->rotor_command[i], d->f_max);
    }
}

/* "+" layout, body FLU: rotor 1 +x, 2 +y, 3 -x, 4 -y; rotors 1, 3 clockwise, 2, 4 counter-clockwise. */
static void mix(const ModelData *d, const double f[N_ROTORS], double U[4]) {
    U[0] = f[0] + f[1] + f[2] + f[3];
    U[1] = d->l * (f[1] - f[3]);
    U[2] = d->l * (f[2] - f[0]);
    U[3] = d->k_m * (f[0] - f[1] + f[2] - f[3]);
}

/* Third column of R(q), the body z axis in the world frame. The homogeneous form divided by |q|^2
 * is the rotation of q / |q|, so it stays a rotation between the RK4 stages, where |q| != 1. */
static void bodyZ(const double s[], double z[3]) {
    const double w = s[S_QW], x = s[S_QX], y = s[S_QY], zq = s[S_QZ];
    const double scale = 1.0 / (w * w + x * x + y * y + zq * zq);
    z[0] = 2.0 * (x * zq + w * y) * scale;
    z[1] = 2.0 * (y * zq - w * x) * scale;
    z[2] = (w * w - x * x - y * y + zq * zq) * scale;
}

/* World-frame acceleration [m/s^2] for thrust U1 along body z, gravity and the external force. */
static void acceleration(const ModelData *d, const double s[], double U1, double acc[3]) {
    double z[3];
    bodyZ(s, z);
    acc[0] = (U1 * z[0] + d->external_force[0]) / d->m;
    acc[1] = (U1 * z[1] + d->external_force[1]) / d->m;
    acc[2] = (U1 * z[2] + d->external_force[2]) / d->m - d->g;
}

static void derivatives(const ModelData *d, const double s[], double ds[]) {
    double f[N_ROTORS], U[4], acc[3];
    const double w = s[S_QW], x = s[S_QX], y = s[S_QY], z = s[S_QZ];
    const double p = s[S_P], q = s[S_Q], r = s[S_R];
    int i;
    rotorThrusts(d, s, f);
    mix(d, f, U);
    acceleration(d, s, U[0], acc);
    ds[S_X] = s[S_VX];
    ds[S_Y] = s[S_VY];
    ds[S_Z] = s[S_VZ];
    ds[S_VX] = acc[0];
    ds[S_VY] = acc[1];
    ds[S_VZ] = acc[2];
    /* q_dot = 1/2 q (x) (0, w_body) */
    ds[S_QW] = 0.5 * (-x * p - y * q - z * r);
    ds[S_QX] = 0.5 * (w * p + y * r - z * q);
    ds[S_QY] = 0.5 * (w * q + z * p - x * r);
    ds[S_QZ] = 0.5 * (w * r + x * q - y * p);
    /* I w_dot = tau - w x (I w) */
    ds[S_P] = (U[1] - (d->Izz - d->Iyy) * q * r) / d->Ixx;
    ds[S_Q] = (U[2] - (d->Ixx - d->Izz) * p * r) / d->Iyy;
    ds[S_R] = (U[3] - (d->Iyy - d->Ixx) * p * q) / d->Izz;
    for (i = 0; i < N_ROTORS; i++) {
        ds[S_ROTOR1 + i] =
            d->tau_motor > 0.0 ? (clampThrust(d->rotor_command[i], d->f_max) - s[S_ROTOR1 + i]) / d->tau_motor
                               : 0.0;
    }
}

/* Scale the quaternion back to unit norm (RK4 keeps it only to its truncation error). */
static void normalizeQuaternion(double s[]) {
    const double norm = sqrt(s[S_QW] * s[S_QW] + s[S_QX] * s[S_QX] + s[S_QY] * s[S_QY] + s[S_QZ] * s[S_QZ]);
    int i;
    for (i = S_QW; i <= S_QZ; i++) s[i] /= norm;
}

static void rk4Step(ModelData *d, double h) {
    double k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], tmp[N_STATES];
    int i;
    derivatives(d, d->s, k1);
    for (i = 0; i < N_STATES; i++) tmp[i] = d->s[i] + 0.5 * h * k1[i];
    derivatives(d, tmp, k2);
    for (i = 0; i < N_STATES; i++) tmp[i] = d->s[i] + 0.5 * h * k2[i];
    derivatives(d, tmp, k3);
    for (i = 0; i < N_STATES; i++) tmp[i] = d->s[i] + h * k3[i];
    derivatives(d, tmp, k4);
    for (i = 0; i < N_STATES; i++) d->s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    normalizeQuaternion(d->s);
}

/* ZYX Euler angles (phi, theta, psi) of the unit quaternion in s, and their rates from the body
 * rates. Angles are principal values: phi, psi in (-pi, pi], theta in [-pi/2, pi/2]. At gimbal lock
 * (cos theta < GIMBAL_LOCK_COS) phi = 0 and psi holds the combined angle (psi - phi at theta = +pi/2,
 * psi + phi at -pi/2); the rates are then phi_dot = 0, theta_dot = q, psi_dot = -p sin(theta), the
 * rate of that combined angle. So every output stays finite. */
static void eulerFromQuaternion(const double s[], double angles[3], double rates[3]) {
    const double w = s[S_QW], x = s[S_QX], y = s[S_QY], z = s[S_QZ];
    const double p = s[S_P], q = s[S_Q], r = s[S_R];
    const double r11 = 1.0 - 2.0 * (y * y + z * z), r21 = 2.0 * (x * y + w * z), r31 = 2.0 * (x * z - w * y);
    const double r32 = 2.0 * (y * z + w * x), r33 = 1.0 - 2.0 * (x * x + y * y);
    const double cth = hypot(r11, r21), sth = -r31;
    angles[1] = atan2(sth, cth);
    if (cth < GIMBAL_LOCK_COS) {
        const double r12 = 2.0 * (x * y - w * z), r22 = 1.0 - 2.0 * (x * x + z * z);
        angles[0] = 0.0;
        angles[2] = atan2(-r12, r22);
        rates[0] = 0.0;
        rates[1] = q;
        rates[2] = -p * sth;
    } else {
        /* sin(phi) = r32 / cos(theta), cos(phi) = r33 / cos(theta) */
        const double qs_rc = (q * r32 + r * r33) / cth; /* q sin(phi) + r cos(phi) */
        angles[0] = atan2(r32, r33);
        angles[2] = atan2(r21, r11);
        rates[0] = p + qs_rc * sth / cth;
        rates[1] = (q * r33 - r * r32) / cth;
        rates[2] = qs_rc / cth;
    }
}

static void calculateValues(ModelData *d) {
    double *out = d->outputs, f[N_ROTORS];
    int i;
    for (i = 0; i <= S_VZ - S_X; i++) out[vr_x - FIRST_OUTPUT + i] = d->s[S_X + i];    /* x .. vz */
    eulerFromQuaternion(d->s, &out[vr_phi - FIRST_OUTPUT], &out[vr_phi_dot - FIRST_OUTPUT]);
    for (i = 0; i <= S_R - S_P; i++) out[vr_p - FIRST_OUTPUT + i] = d->s[S_P + i];     /* p q r */
    for (i = 0; i <= S_QZ - S_QW; i++) out[vr_qw - FIRST_OUTPUT + i] = d->s[S_QW + i]; /* qw .. qz */
    rotorThrusts(d, d->s, f);
    mix(d, f, &out[vr_U1 - FIRST_OUTPUT]);
    acceleration(d, d->s, out[vr_U1 - FIRST_OUTPUT], &out[vr_ax - FIRST_OUTPUT]);
}

/* The rigid-body state from the initial-state parameters x0 .. r0: position, velocity and rates
 * copied, the ZYX Euler angles turned into q = qz(psi) qy(theta) qx(phi), with w >= 0. */
static void setInitialState(ModelData *d) {
    const double *init = d->initial;
    const double hphi = 0.5 * init[vr_phi0 - FIRST_INITIAL], hth = 0.5 * init[vr_theta0 - FIRST_INITIAL];
    const double hpsi = 0.5 * init[vr_psi0 - FIRST_INITIAL];
    const double cr = cos(hphi), sr = sin(hphi), cp = cos(hth), sp = sin(hth), cy = cos(hpsi), sy = sin(hpsi);
    const double sign = cr * cp * cy + sr * sp * sy < 0.0 ? -1.0 : 1.0;
    int i;
    for (i = 0; i <= S_VZ - S_X; i++) d->s[S_X + i] = init[vr_x0 - FIRST_INITIAL + i];
    for (i = 0; i <= S_R - S_P; i++) d->s[S_P + i] = init[vr_p0 - FIRST_INITIAL + i];
    d->s[S_QW] = sign * (cr * cp * cy + sr * sp * sy);
    d->s[S_QX] = sign * (sr * cp * cy - cr * sp * sy);
    d->s[S_QY] = sign * (cr * sp * cy + sr * cp * sy);
    d->s[S_QZ] = sign * (cr * cp * sy - sr * sp * cy);
    normalizeQuaternion(d->s);
}

/* The first state or output that is not finite ("state qw", "output psi_dot"), or NULL: an OK
 * status always comes with finite states and outputs. */
static const char *firstNonFinite(const ModelData *d, const char **kind) {
    int i;
    for (i = 0; i < N_STATES; i++) {
        if (!isfinite(d->s[i])) {
            *kind = "state";
            return stateNames[i];
        }
    }
    for (i = 0; i < N_VARIABLES - FIRST_OUTPUT; i++) {
        if (!isfinite(d->outputs[i])) {
            *kind = "output";
            return variableNames[FIRST_OUTPUT + i];
        }
    }
    return NULL;
}

/* Defaults, equal to the start values of modelDescription.xml: both copy quadcosim's VehicleParams()
 * (quadcosim/vehicle.py, the one definition) and the wrapper's default integration step;
 * tests/fmu/test_fmu_standard.py checks that C, XML and Python agree. */
void setStartValues(ModelInstance *comp) {
    ModelData *d = &comp->data;
    int i;
    memset(d, 0, sizeof(*d));
    d->m = HOVER_DEFAULT_MASS_KG;
    d->g = DEFAULT_GRAVITY_M_S2;
    d->Ixx = 0.023;
    d->Iyy = 0.023;
    d->Izz = 0.046;
    d->l = 0.225;
    d->k_m = 0.016;
    d->f_max = HOVER_DEFAULT_MASS_KG * DEFAULT_GRAVITY_M_S2 * DEFAULT_THRUST_TO_WEIGHT / N_ROTORS;
    d->tau_motor = 0.0;
    d->h_internal = 0.001;
    for (i = 0; i < N_ROTORS; i++) d->rotor_command[i] = HOVER_DEFAULT_MASS_KG * DEFAULT_GRAVITY_M_S2 / N_ROTORS;
    setInitialState(d);
    calculateValues(d);
}

/* Range check of one parameter; logs and returns Error when the value is not allowed. */
static Status checkParameter(ModelInstance *comp, VariableReference vr, double value) {
    const char *name = variableNames[vr];
    if (!isfinite(value)) {
        logMessage(comp, Error, "logStatusError", "%s must be finite, got %g", name, value);
        return Error;
    }
    switch (vr) {
    case vr_m: case vr_Ixx: case vr_Iyy: case vr_Izz: case vr_l: case vr_k_m: case vr_f_max:
        if (!(value > 0.0)) {
            logMessage(comp, Error, "logStatusError", "%s must be > 0, got %.17g", name, value);
            return Error;
        }
        break;
    case vr_tau_motor: case vr_g:
        if (!(value >= 0.0)) {
            logMessage(comp, Error, "logStatusError", "%s must be >= 0, got %.17g", name, value);
            return Error;
        }
        break;
    case vr_h_internal:
        if (!(value >= H_INTERNAL_MIN && value <= H_INTERNAL_MAX)) {
            logMessage(comp, Error, "logStatusError", "h_internal must be within [%g, %g] s, got %.17g",
                       H_INTERNAL_MIN, H_INTERNAL_MAX, value);
            return Error;
        }
        break;
    case vr_theta0: /* the ZYX principal range; theta0 = +-pi/2 itself is fine for the quaternion state */
        if (!(fabs(value) <= HALF_PI)) {
            logMessage(comp, Error, "logStatusError", "theta0 must be within [-pi/2, pi/2], got %.17g", value);
            return Error;
        }
        break;
    default: break;
    }
    return OK;
}

Status initializeModel(ModelInstance *comp) {
    ModelData *d = &comp->data;
    VariableReference vr;
    const char *bad, *kind = "";
    int i;
    for (vr = FIRST_PARAMETER; vr < FIRST_OUTPUT; vr++) {
        if (checkParameter(comp, vr, *parameterSlot(d, vr)) != OK) return Error;
    }
    setInitialState(d);
    for (i = 0; i < N_ROTORS; i++) d->s[S_ROTOR1 + i] = clampThrust(d->rotor_command[i], d->f_max);
    d->steps = 0;
    calculateValues(d);
    bad = firstNonFinite(d, &kind);
    if (bad != NULL) {
        logMessage(comp, Error, "logStatusError", "%s %s of the initial state is not finite", kind, bad);
        return Error;
    }
    return OK;
}

double modelTime(const ModelInstance *comp) {
    return comp->startTime + (double)comp->data.steps * comp->data.h_internal;
}

Status getFloat64(ModelInstance *comp, VariableReference vr, double *value) {
    ModelData *d = &comp->data;
    if (vr < FIRST_PARAMETER) {
        *value = vr <= vr_f4 ? d->rotor_command[vr - vr_f1] : d->external_force[vr - vr_Fx];
    } else if (vr < FIRST_OUTPUT) {
        *value = *parameterSlot(d, vr);
    } else if (vr < N_VARIABLES) {
        *value = d->outputs[vr - FIRST_OUTPUT];
    } else {
        logMessage(comp, Error, "logStatusError", "Get Float64: unknown value reference %u", (unsigned)vr);
        return Error;
    }
    return OK;
}

Status setFloat64(ModelInstance *comp, VariableReference vr, double value) {
    ModelData *d = &comp->data;
    if (vr >= N_VARIABLES) {
        logMessage(comp, Error, "logStatusError", "Set Float64: unknown value reference %u", (unsigned)vr);
        return Error;
    }
    if (vr >= FIRST_OUTPUT) {
        logMessage(comp, Error, "logStatusError", "Set Float64 is not allowed for value reference %u (%s, an output)",
                   (unsigned)vr, variableNames[vr]);
        return Error;
    }
    if (vr < FIRST_PARAMETER) {
        if (!isfinite(value)) {
            logMessage(comp, Error, "logStatusError", "input %s must be finite, got %g at t = %.17g",
                       variableNames[vr], value, modelTime(comp));
            return Error;
        }
        if (vr <= vr_f4) d->rotor_command[vr - vr_f1] = value;
        else d->external_force[vr - vr_Fx] = value;
        return OK;
    }
    if (comp->state != ModelStateInstantiated && comp->state != ModelStateInitializationMode) {
        logMessage(comp, Error, "logStatusError",
                   "%s of parameter %s is not allowed in state %s (allowed: Instantiated, "
                   "InitializationMode)",
                   setFloat64Function, variableNames[vr], modelStateName(comp->state));
        return Error;
    }
    if (checkParameter(comp, vr, value) != OK) return Error;
    *parameterSlot(d, vr) = value;
    return OK;
}

/* One communication step: stepSize (finite, > 0: checked by the boilerplate's DoStep) must be a whole multiple n
 * of h_internal with n <= MAX_STEPS_PER_DO_STEP, and currentTime the FMU's own time. A step that
 * makes a state or an output non-finite is undone: the instance keeps its last good state and time. */
Status doModelStep(ModelInstance *comp, double currentTime, double stepSize) {
    ModelData *d = &comp->data;
    const double h = d->h_internal, now = modelTime(comp);
    const double n = floor(stepSize / h + 0.5); /* h >= H_INTERNAL_MIN: finite unless stepSize is huge */
    double saved_s[N_STATES], saved_outputs[N_VARIABLES - FIRST_OUTPUT];
    const char *bad, *kind = "";
    unsigned long long i, count;
    if (!(n <= (double)MAX_STEPS_PER_DO_STEP)) {
        logMessage(comp, Error, "logStatusError",
                   "communicationStepSize %.10g needs %.10g internal steps, more than the limit %llu", stepSize, n,
                   MAX_STEPS_PER_DO_STEP);
        return Error;
    }
    if (n < 1.0 || fabs(n * h - stepSize) > STEP_TOLERANCE * fmax(1.0, stepSize)) {
        logMessage(comp, Error, "logStatusError",
                   "communicationStepSize %.17g is not a multiple of h_internal %.17g", stepSize, h);
        return Error;
    }
    if (fabs(currentTime - now) > STEP_TOLERANCE * fmax(1.0, fabs(now)) + 0.01 * h) {
        logMessage(comp, Error, "logStatusError", "expected currentCommunicationPoint = %.17g, got %.17g",
                   now, currentTime);
        return Error;
    }
    count = (unsigned long long)n; /* 1 .. MAX_STEPS_PER_DO_STEP */
    memcpy(saved_s, d->s, sizeof(saved_s));
    memcpy(saved_outputs, d->outputs, sizeof(saved_outputs));
    for (i = 0; i < count; i++) rk4Step(d, h);
    calculateValues(d);
    bad = firstNonFinite(d, &kind);
    if (bad != NULL) {
        memcpy(d->s, saved_s, sizeof(saved_s));
        memcpy(d->outputs, saved_outputs, sizeof(saved_outputs));
        logMessage(comp, Error, "logStatusError",
                   "%s %s became non-finite in the step from t = %.17g to %.17g; the instance keeps t = %.17g",
                   kind, bad, now, comp->startTime + (double)(d->steps + count) * h, now);
        return Error;
    }
    d->steps += count;
    return OK;
}
