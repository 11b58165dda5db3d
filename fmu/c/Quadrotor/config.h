/* Quadrotor model configuration: identifier, GUID and instantiation token, value references, state
 * indices, model data. The value references here and the variable table of fmu/description.py, which
 * renders the FMI 2.0 and FMI 3.0 model descriptions, must agree; tests/fmu checks them against each
 * other, and the GUID and token against the descriptions. */
#ifndef QUADROTOR_CONFIG_H
#define QUADROTOR_CONFIG_H

#define MODEL_IDENTIFIER Quadrotor
#define MODEL_GUID "{a7aa374d-238e-4825-856b-fc75dbbee356}"                /* FMI 2.0 guid */
#define MODEL_INSTANTIATION_TOKEN "{b8da69c1-14bc-42dc-a871-c94da31fd982}" /* FMI 3.0, never the GUID */

#define N_ROTORS 4

typedef enum {
    /* inputs */
    vr_f1 = 0, vr_f2, vr_f3, vr_f4, vr_Fx, vr_Fy, vr_Fz,
    /* parameters */
    vr_m, vr_g, vr_Ixx, vr_Iyy, vr_Izz, vr_l, vr_k_m, vr_f_max, vr_tau_motor, vr_h_internal,
    /* initial state (parameters) */
    vr_x0, vr_y0, vr_z0, vr_vx0, vr_vy0, vr_vz0, vr_phi0, vr_theta0, vr_psi0, vr_p0, vr_q0, vr_r0,
    /* outputs */
    vr_x, vr_y, vr_z, vr_vx, vr_vy, vr_vz, vr_phi, vr_theta, vr_psi,
    vr_phi_dot, vr_theta_dot, vr_psi_dot, vr_p, vr_q, vr_r,
    vr_qw, vr_qx, vr_qy, vr_qz, vr_U1, vr_U2, vr_U3, vr_U4, vr_ax, vr_ay, vr_az,
    N_VARIABLES
} ValueReference;

/* FMI 3.0 requires one independent variable: "time", the FMU's own time startTime + steps * h_internal.
 * Only the FMI 3.0 description declares it, after the model's variables, so that the FMI 2.0 value
 * references stay as they were; fmi3_cosim.c answers it. */
#define vr_time N_VARIABLES

#define FIRST_INPUT vr_f1
#define FIRST_PARAMETER vr_m
#define FIRST_INITIAL vr_x0
#define FIRST_OUTPUT vr_x

/* Limits of the internal grid, checked on every call (readme.md, "Errors"). */
#define H_INTERNAL_MIN 1e-5                  /* smallest h_internal [s] */
#define H_INTERNAL_MAX 1e-2                  /* largest h_internal [s] */
#define MAX_STEPS_PER_DO_STEP 10000000ULL    /* internal steps one DoStep may take (1.5-3 s of CPU) */

/* Index of each integrated state in ModelData.s, the RK4 state vector. Position, velocity and body
 * rates keep the order of the initial-state parameters x0..vz0, p0..r0 and of the outputs x..vz,
 * p q r, and the quaternion that of the outputs qw..qz; model.c checks it at compile time. */
typedef enum {
    S_X = 0, S_Y, S_Z,       /* position, world frame [m] */
    S_VX, S_VY, S_VZ,        /* velocity, world frame [m/s] */
    S_QW, S_QX, S_QY, S_QZ,  /* attitude quaternion world <- body, scalar first; unit norm after each step */
    S_P, S_Q, S_R,           /* body rates [rad/s] */
    S_ROTOR1, S_ROTOR2, S_ROTOR3, S_ROTOR4, /* applied rotor thrusts [N], used when tau_motor > 0 */
    N_STATES
} StateIndex;

#define N_INITIAL_STATES (vr_r0 - vr_x0 + 1) /* x0 .. r0: position, velocity, ZYX Euler angles, rates */

typedef struct {
    double m, g, Ixx, Iyy, Izz, l, k_m, f_max, tau_motor, h_internal;
    double initial[N_INITIAL_STATES];  /* x0 .. r0, indexed by value reference - FIRST_INITIAL */
    double rotor_command[N_ROTORS];    /* f1..f4 as set [N] */
    double external_force[3];          /* Fx, Fy, Fz world frame [N] */
    double s[N_STATES];                /* integrated state, indexed by StateIndex */
    double outputs[N_VARIABLES - FIRST_OUTPUT];
    unsigned long long steps;          /* internal steps taken: t = startTime + steps * h_internal */
} ModelData;

#endif
