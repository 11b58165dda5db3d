/* The compiled step of a flight (docs/architecture.md, docs/experiments.md): a chunk of control
 * steps per call, each the controllers' (compiled_controllers.c), the mixer's and the plant
 * FMU's own step functions, writing the flight record. Built at first use with the system C
 * compiler into quadcosim's cache (scenarios/flight/compiled_library.py) and driven by
 * scenarios/flight/compiled_flight.py. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <time.h>

#include "compiled_step.h"

int64_t now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

static void put3(double *to, const double *v) {
    to[0] = v[0];
    to[1] = v[1];
    to[2] = v[2];
}

/* The plant's `steps` communication steps with the rotor thrusts and the wind held, in one
 * doStep of steps * step_s (fmu/plant.py Plant.step_outputs: our FMU's held steps; the caller
 * makes steps > 1 only for it), the outputs read when `read`: 0, or the index of the FMI
 * function that failed (1 set, 2 do step, 3 get; 4 terminated) */
int plant_step(Flight *f, const double *rotors, const double *wind, int64_t steps, int read) {
    for (int i = 0; i < 4; ++i) {
        f->inputs[i] = rotors[i];
    }
    for (int i = 0; i < 3; ++i) {
        f->inputs[4 + i] = wind[i];
    }
    double t = f->start_time_s + (double)f->plant_steps * f->step_s;
    double size = steps == 1 ? f->step_s : (double)steps * f->step_s;
    size_t n_in = (size_t)f->n_inputs, n_out = (size_t)f->n_outputs;
    int status;
    if (f->fmi3) {
        _Bool event = 0, terminate = 0, early = 0;
        double last = 0.0;
        status = ((Fmi3Set)f->set_real)(f->component, f->input_refs, n_in, f->inputs, n_in);
        if (status > 1) {
            f->fmi_status = status;
            return 1;
        }
        status = ((Fmi3DoStep)f->do_step)(f->component, t, size, 1, &event, &terminate,
                                          &early, &last);
        if (status > 1 || terminate) {
            f->fmi_status = status;
            return status > 1 ? 2 : 4;
        }
        f->plant_steps += steps;
        if (!read) {
            return 0;
        }
        status = ((Fmi3Get)f->get_real)(f->component, f->output_refs, n_out, f->outputs, n_out);
    } else {
        status = ((Fmi2Set)f->set_real)(f->component, f->input_refs, n_in, f->inputs);
        if (status > 1) {
            f->fmi_status = status;
            return 1;
        }
        status = ((Fmi2DoStep)f->do_step)(f->component, t, size, 1);
        if (status > 1) {
            f->fmi_status = status;
            return 2;
        }
        f->plant_steps += steps;
        if (!read) {
            return 0;
        }
        status = ((Fmi2Get)f->get_real)(f->component, f->output_refs, n_out, f->outputs);
    }
    if (status > 1) {
        f->fmi_status = status;
        return 3;
    }
    return 0;
}

/* The 12 values of a VehicleState from the plant's outputs */
void state_of(const Flight *f, double *state) {
    for (int g = 0; g < 4; ++g) {
        for (int i = 0; i < 3; ++i) {
            state[3 * g + i] = f->outputs[f->state_index[g] + i];
        }
    }
}

/* After step k's plant steps (`failed`: plant_step's), whether the flight goes on: the step
 * counted, else f->stop says why not (the plant refused, the position error passed the
 * bound: simulate.py's check against the reference of step k + 1) */
int step_flown(Flight *f, int64_t k, int failed) {
    if (failed) {
        f->failed_function = failed;
        f->stop = failed == 4 ? STOP_TERMINATED : STOP_FMI;
        return 0;
    }
    f->completed_steps = k + 1;
    const double *at_m = &f->outputs[f->state_index[0]];
    const double *r = &f->reference.ref_position[3 * (k + 1)];
    double ex = at_m[0] - r[0], ey = at_m[1] - r[1], ez = at_m[2] - r[2];
    if (!(ex * ex + ey * ey + ez * ez <= f->bound_sq_m2)) {
        f->stop = STOP_DIVERGED;
        return 0;
    }
    return 1;
}

/* Fly control steps start..stop-1 of scenarios/flight/simulate.py's loop with the pid
 * controller (p NULL) or the parallel controller (its MPC channel p) in process: per step the
 * state from the plant's outputs, the controller and the mixer (timed), the record's row, the
 * plant's step, the divergence bound. Stops early with f->stop saying why; f->completed_steps
 * counts the steps flown. u_mpc (not NULL): step `start` is the one a solve stopped, and these
 * are its plan's first input (U1..U4), solved in solve_ms [ms]. */
EXPORT void fly_chunk(const PidParams *c, PidState *s, MpcChannelState *p, Flight *f,
                      int64_t start, int64_t stop, const double *u_mpc, double solve_ms) {
    f->stop = STOP_DONE;
    for (int64_t k = start; k < stop; ++k) {
        double state[12], u[4], rotors[4];
        state_of(f, state);
        double t = (double)k * c->control_period_s;
        int64_t begin = now_ns();
        int solved = u_mpc != NULL && k == start; /* the step a solve stopped, its plan given */
        if (solved) {
            begin = p->pending_begin_ns;
            finish_solved_step(c, p, state, u_mpc, u);
        } else if (p != NULL && p->kind != KIND_PARALLEL) {
            p->pending_begin_ns = begin;
            f->stop = STOP_SOLVE;
            return;
        } else {
            int ok = p == NULL ? pid_thrust_torque(c, s, &f->reference, k, t, state, u)
                               : parallel_thrust_torque(c, s, p, &f->reference, k, t, state, u);
            if (ok == 2) {
                p->pending_begin_ns = begin;
                f->stop = STOP_SOLVE;
                return;
            }
            if (!ok) {
                f->stop = STOP_PYTHON;
                return;
            }
        }
        mix(c, u, rotors);
        double controller_ms = (double)(now_ns() - begin) / 1e6;
        const double *wind = &f->wind[3 * k];
        double *row = f->table + k * f->width;
        const int64_t *at = f->offset;
        row[at[COL_TIME]] = t;
        for (int g = 0; g < 4; ++g) {
            put3(&row[at[COL_POSITION + g]], &state[3 * g]);
        }
        put3(&row[at[COL_REFERENCE]], &f->reference.ref_position[3 * k]);
        put3(&row[at[COL_REF_VELOCITY]], &f->reference.ref_velocity[3 * k]);
        put3(&row[at[COL_WIND]], wind);
        for (int i = 0; i < 4; ++i) {
            row[at[COL_THRUST_TORQUE] + i] = u[i];
            row[at[COL_ROTORS] + i] = rotors[i];
        }
        int pid_gains = p == NULL || p->kind == KIND_PARALLEL;
        row[at[COL_ALPHA]] = p != NULL && p->kind == KIND_PARALLEL ? s->alpha : NAN;
        f->triggered[k] = (unsigned char)solved;
        row[at[COL_SOLVE_MS]] = solved ? solve_ms : 0.0;
        row[at[COL_CONTROLLER_MS]] = controller_ms;
        row[at[COL_RESPONSE_MS]] = f->response_ms;
        double gains[3] = {NAN, NAN, NAN};
        if (pid_gains) {
            gains[0] = (s->kp[0] + s->kp[1] + s->kp[2]) / 3.0;
            gains[1] = (s->ki[0] + s->ki[1] + s->ki[2]) / 3.0;
            gains[2] = (s->kd[0] + s->kd[1] + s->kd[2]) / 3.0;
        }
        put3(&row[at[COL_GAINS]], gains);
        if (!step_flown(f, k, plant_step(f, rotors, wind, 1, 1))) {
            return;
        }
    }
}
