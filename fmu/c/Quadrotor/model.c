/* Quadrotor rigid-body model: Newton-Euler dynamics, ZYX Euler kinematics, "+" rotor mixing,
 * per-rotor clamp, optional first-order motor lag, fixed-step RK4. Equations: readme.md. */
#include <math.h>
#include <string.h>

#include "model.h"

#define HOVER_DEFAULT_MASS_KG 1.400
#define DEFAULT_GRAVITY_M_S2 9.810
#define DEFAULT_THRUST_TO_WEIGHT 2.0
#define STEP_TOLERANCE 1e-9 /* relative tolerance for "communication step is a multiple of h" */
#define HALF_PI 1.57079632679489661923

/* Compile-time check (C99 has no static_assert): a false condition makes a negative array size. */
#define STATIC_ASSERT(condition, name) typedef char static_assert_##name[(condition) ? 1 : -1]

/* The copies below between state, initial-state parameters and outputs rely on equal layouts. */
STATIC_ASSERT(N_STATES == N_RIGID_STATES + N_ROTORS, one_state_per_rotor);
STATIC_ASSERT(vr_r0 - vr_x0 == S_R - S_X, initial_state_order);
STATIC_ASSERT(vr_psi - vr_x == S_PSI - S_X, output_pose_order);
STATIC_ASSERT(vr_r - vr_p == S_R - S_P, output_rate_order);

static const char *const variableNames[N_VARIABLES] = {
    "f1", "f2", "f3", "f4", "Fx", "Fy", "Fz",
    "m", "g", "Ixx", "Iyy", "Izz", "l", "k_m", "f_max", "tau_motor", "h_internal",
    "x0", "y0", "z0", "vx0", "vy0", "vz0", "phi0", "theta0", "psi0", "p0", "q0", "r0",
    "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "phi_dot", "theta_dot", "psi_dot",
    "p", "q", "r", "qw", "qx", "qy", "qz", "U1", "U2", "U3", "U4", "ax", "ay", "az"};

static const char *const stateNames[N_STATES] = {
    [S_X] = "x", [S_Y] = "y", [S_Z] = "z", [S_VX] = "vx", [S_VY] = "vy", [S_VZ] = "vz",
    [S_PHI] = "phi", [S_THETA] = "theta", [S_PSI] = "psi", [S_P] = "p", [S_Q] = "q", [S_R] = "r",
    [S_ROTOR1] = "rotor thrust 1", [S_ROTOR2] = "rotor thrust 2", [S_ROTOR3] = "rotor thrust 3",
    [S_ROTOR4] = "rotor thrust 4"};

static double *parameterSlot(ModelData *d, fmi2ValueReference vr) {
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

/* World-frame acceleration [m/s^2] for thrust U1 along body z, gravity and the external force. */
static void acceleration(const ModelData *d, const double s[], double U1, double acc[3]) {
    const double cphi = cos(s[S_PHI]), sphi = sin(s[S_PHI]), cth = cos(s[S_THETA]), sth = sin(s[S_THETA]);
    const double cpsi = cos(s[S_PSI]), spsi = sin(s[S_PSI]);
    acc[0] = (U1 * (cphi * sth * cpsi + sphi * spsi) + d->external_force[0]) / d->m;
    acc[1] = (U1 * (cphi * sth * spsi - sphi * cpsi) + d->external_force[1]) / d->m;
    acc[2] = (U1 * (cphi * cth) + d->external_force[2]) / d->m - d->g;
}

/* ZYX Euler angle rates (phi_dot, theta_dot, psi_dot) from body rates. */
static void eulerRates(const double s[], double rates[3]) {
    const double cphi = cos(s[S_PHI]), sphi = sin(s[S_PHI]), cth = cos(s[S_THETA]), tth = tan(s[S_THETA]);
    const double p = s[S_P], q = s[S_Q], r = s[S_R];
    rates[0] = p + (q * sphi + r * cphi) * tth;
    rates[1] = q * cphi - r * sphi;
    rates[2] = (q * sphi + r * cphi) / cth;
}

static void derivatives(const ModelData *d, const double s[], double ds[]) {
    double f[N_ROTORS], U[4], acc[3];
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
    eulerRates(s, &ds[S_PHI]); /* phi theta psi */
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
}

static void calculateValues(ModelData *d) {
    double *out = d->outputs, f[N_ROTORS];
    const double hphi = 0.5 * d->s[S_PHI], hth = 0.5 * d->s[S_THETA], hpsi = 0.5 * d->s[S_PSI];
    const double cr = cos(hphi), sr = sin(hphi), cp = cos(hth), sp = sin(hth), cy = cos(hpsi), sy = sin(hpsi);
    int i;
    for (i = 0; i <= S_PSI - S_X; i++) out[vr_x - FIRST_OUTPUT + i] = d->s[S_X + i]; /* x .. psi */
    eulerRates(d->s, &out[vr_phi_dot - FIRST_OUTPUT]);
    for (i = 0; i <= S_R - S_P; i++) out[vr_p - FIRST_OUTPUT + i] = d->s[S_P + i];   /* p q r */
    out[vr_qw - FIRST_OUTPUT] = cr * cp * cy + sr * sp * sy; /* ZYX: q = qz(psi) qy(theta) qx(phi) */
    out[vr_qx - FIRST_OUTPUT] = sr * cp * cy - cr * sp * sy;
    out[vr_qy - FIRST_OUTPUT] = cr * sp * cy + sr * cp * sy;
    out[vr_qz - FIRST_OUTPUT] = cr * cp * sy - sr * sp * cy;
    rotorThrusts(d, d->s, f);
    mix(d, f, &out[vr_U1 - FIRST_OUTPUT]);
    acceleration(d, d->s, out[vr_U1 - FIRST_OUTPUT], &out[vr_ax - FIRST_OUTPUT]);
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
    memcpy(&d->s[S_X], d->initial, sizeof(d->initial)); /* x0 .. r0 -> x .. r */
    calculateValues(d);
}

/* Range check of one parameter; logs and returns fmi2Error when the value is not allowed. */
static fmi2Status checkParameter(ModelInstance *comp, fmi2ValueReference vr, double value) {
    const char *name = variableNames[vr];
    if (!isfinite(value)) {
        logMessage(comp, fmi2Error, "logStatusError", "%s must be finite, got %g", name, value);
        return fmi2Error;
    }
    switch (vr) {
    case vr_m: case vr_Ixx: case vr_Iyy: case vr_Izz: case vr_l: case vr_k_m: case vr_f_max: case vr_h_internal:
        if (!(value > 0.0)) {
            logMessage(comp, fmi2Error, "logStatusError", "%s must be > 0, got %.17g", name, value);
            return fmi2Error;
        }
        break;
    case vr_tau_motor: case vr_g:
        if (!(value >= 0.0)) {
            logMessage(comp, fmi2Error, "logStatusError", "%s must be >= 0, got %.17g", name, value);
            return fmi2Error;
        }
        break;
    case vr_theta0:
        if (!(fabs(value) < HALF_PI)) {
            logMessage(comp, fmi2Error, "logStatusError",
                       "theta0 must be within (-pi/2, pi/2) (ZYX Euler singularity), got %.17g", value);
            return fmi2Error;
        }
        break;
    default: break;
    }
    return fmi2OK;
}

fmi2Status initializeModel(ModelInstance *comp) {
    ModelData *d = &comp->data;
    fmi2ValueReference vr;
    int i;
    for (vr = FIRST_PARAMETER; vr < FIRST_OUTPUT; vr++) {
        if (checkParameter(comp, vr, *parameterSlot(d, vr)) != fmi2OK) return fmi2Error;
    }
    memcpy(&d->s[S_X], d->initial, sizeof(d->initial)); /* x0 .. r0 -> x .. r */
    for (i = 0; i < N_ROTORS; i++) d->s[S_ROTOR1 + i] = clampThrust(d->rotor_command[i], d->f_max);
    d->steps = 0;
    calculateValues(d);
    return fmi2OK;
}

double modelTime(const ModelInstance *comp) {
    return comp->startTime + (double)comp->data.steps * comp->data.h_internal;
}

fmi2Status getFloat64(ModelInstance *comp, fmi2ValueReference vr, double *value) {
    ModelData *d = &comp->data;
    if (vr < FIRST_PARAMETER) {
        *value = vr <= vr_f4 ? d->rotor_command[vr - vr_f1] : d->external_force[vr - vr_Fx];
    } else if (vr < FIRST_OUTPUT) {
        *value = *parameterSlot(d, vr);
    } else if (vr < N_VARIABLES) {
        *value = d->outputs[vr - FIRST_OUTPUT];
    } else {
        logMessage(comp, fmi2Error, "logStatusError", "Get Float64: unknown value reference %u", (unsigned)vr);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status setFloat64(ModelInstance *comp, fmi2ValueReference vr, double value) {
    ModelData *d = &comp->data;
    if (vr >= N_VARIABLES) {
        logMessage(comp, fmi2Error, "logStatusError", "Set Float64: unknown value reference %u", (unsigned)vr);
        return fmi2Error;
    }
    if (vr >= FIRST_OUTPUT) {
        logMessage(comp, fmi2Error, "logStatusError", "Set Float64 is not allowed for value reference %u (%s, an output)",
                   (unsigned)vr, variableNames[vr]);
        return fmi2Error;
    }
    if (vr < FIRST_PARAMETER) {
        if (!isfinite(value)) {
            logMessage(comp, fmi2Error, "logStatusError", "input %s must be finite, got %g at t = %.17g",
                       variableNames[vr], value, modelTime(comp));
            return fmi2Error;
        }
        if (vr <= vr_f4) d->rotor_command[vr - vr_f1] = value;
        else d->external_force[vr - vr_Fx] = value;
        return fmi2OK;
    }
    if (comp->state != ModelStateInstantiated && comp->state != ModelStateInitializationMode) {
        logMessage(comp, fmi2Error, "logStatusError", "parameter %s can only be set before initialization ends",
                   variableNames[vr]);
        return fmi2Error;
    }
    if (checkParameter(comp, vr, value) != fmi2OK) return fmi2Error;
    *parameterSlot(d, vr) = value;
    return fmi2OK;
}

fmi2Status doModelStep(ModelInstance *comp, double currentTime, double stepSize) {
    ModelData *d = &comp->data;
    const double h = d->h_internal, now = modelTime(comp);
    const double n = floor(stepSize / h + 0.5);
    unsigned long long i, count;
    if (n < 1.0 || fabs(n * h - stepSize) > STEP_TOLERANCE * fmax(1.0, stepSize)) {
        logMessage(comp, fmi2Error, "logStatusError",
                   "communicationStepSize %.17g is not a multiple of h_internal %.17g", stepSize, h);
        return fmi2Error;
    }
    if (fabs(currentTime - now) > STEP_TOLERANCE * fmax(1.0, fabs(now)) + 0.01 * h) {
        logMessage(comp, fmi2Error, "logStatusError", "expected currentCommunicationPoint = %.17g, got %.17g",
                   now, currentTime);
        return fmi2Error;
    }
    count = (unsigned long long)n;
    for (i = 0; i < count; i++) {
        rk4Step(d, h);
        d->steps++;
    }
    for (i = 0; i < N_STATES; i++) {
        if (!isfinite(d->s[i])) {
            logMessage(comp, fmi2Error, "logStatusError", "state %s became non-finite at t = %.17g",
                       stateNames[i], modelTime(comp));
            return fmi2Error;
        }
    }
    calculateValues(d);
    return fmi2OK;
}
