/* The timed flight's task programs (controller/task_programs.py PidProgram and
 * mpc_task_programs.py ParallelProgram, inline): what each task computes when its job first
 * gets the core, from what the others had published then, and what it publishes at its
 * modelled completion. The controllers' arithmetic is compiled_controllers.c's. */
#include <math.h>

#include "timed_step.h"

static void copy(double *to, const double *from, int n) {
    for (int i = 0; i < n; ++i) {
        to[i] = from[i];
    }
}

/* The position task: the PID's setpoint, and (parallel) |e|, alpha and the event trigger's
 * decision (EventTrigger.should_solve) */
static int64_t start_position(const PidParams *c, PidState *s, MpcChannelState *p, Flight *f,
                              Timed *t, int64_t task) {
    int64_t k = t->sample_step[task];
    double *out = t->position_pending;
    if (!pid_setpoint(c, s, &f->reference, k, (double)k * c->control_period_s, t->sample[task], out)) {
        f->stop = STOP_PYTHON;
        return -1;
    }
    out[SETPOINT_VALUES] = s->error_norm_m;
    out[SETPOINT_VALUES + 1] = s->alpha;
    out[SETPOINT_VALUES + 2] = 0.0;
    if (p != NULL) {
        double error_m = s->error_norm_m;
        p->steps += 1;
        int solve = !p->has_plan || p->age_steps >= p->control_horizon ||
                    error_m > p->delta_m + p->sigma * p->error_at_solve_m;
        out[SETPOINT_VALUES + 2] = (double)solve;
    }
    return t->cost_ns[task][0];
}

/* Executive._budget_us's numerator [ns]: what the open job of solver task `task` may take to
 * meet its deadline, less the higher-priority releases before it and the rest of its own
 * chain (each at its last cost) */
static int64_t budget_ns(const Timed *t, int64_t task) {
    const int64_t *job = &t->jobs[t->open[task] * JOB_FIELDS];
    int64_t start = job[J_START], deadline = job[J_DEADLINE], demand = 0;
    for (int64_t higher = 0; higher < task; ++higher) { /* every task is clocked */
        int64_t period = t->period_ns[higher];
        int64_t releases = (deadline - 1) / period - start / period;
        demand += (releases > 0 ? releases : 0) * t->last_cost_ns[higher];
    }
    for (int64_t lower = task + 1; lower < t->n_tasks; ++lower) {
        int64_t row = t->open[lower];
        if (row >= 0 && t->jobs[row * JOB_FIELDS + J_RELEASE] == job[J_RELEASE]) {
            demand += t->last_cost_ns[lower];
        }
    }
    return deadline - start - demand;
}

/* The MPC task: Python solves (the job waits with t->solve_task set, -1) every time (the pure
 * MPC: its whole activation, MpcProgram.run; the cascade: its plan) or where the parallel
 * controller's trigger fired; else the parallel's stored plan replayed (EventTrigger.replay) */
static int64_t start_mpc(MpcChannelState *p, Timed *t, int64_t task) {
    if (p->kind != KIND_PARALLEL || t->asynchronous) {
        if (!t->solve_ready) {
            t->solve_task = task;
            t->solve_budget_ns = t->cap ? budget_ns(t, task) : 0;
            return -1;
        }
        t->solve_ready = 0;
        t->mpc_pending_solved = 1;
        t->mpc_pending_solve_ms = t->solve_given_ms;
        if (p->kind == KIND_MPC) {
            copy(t->attitude_pending, t->solve_command, COMMAND_VALUES);
            t->attitude_writes = 1;
        } else { /* the cascade's plan, the async parallel's (at its |e|) */
            t->plan_pending_error_m = t->solve_error_m;
            t->plan_pending = t->solve_plan;
            t->plan_pending_rows = t->solve_plan_rows;
            t->plan_pending_id = t->solve_plan_id;
            t->plan_pending_step = t->sample_step[task];
        }
        return t->solve_cost_ns;
    }
    if (t->position_out[SETPOINT_VALUES + 2] != 0.0) {
        if (!t->solve_ready) {
            p->pending_error_m = t->position_out[SETPOINT_VALUES];
            t->solve_task = task;
            t->solve_budget_ns = t->cap ? budget_ns(t, task) : 0;
            return -1;
        }
        t->solve_ready = 0;
        copy(t->mpc_pending, t->solve_u, 4);
        t->mpc_pending_solved = 1;
        t->mpc_pending_solve_ms = t->solve_given_ms;
        return t->solve_cost_ns;
    }
    p->last_row = p->age_steps;
    copy(t->mpc_pending, &p->plan_inputs[4 * p->age_steps], 4);
    p->age_steps += 1;
    t->mpc_pending_solved = 0;
    return t->nothing_ns;
}

/* The cascade's attitude task (CascadeProgram.run): the plan in use at its age, its thrust and
 * the attitude loop's torques for its roll, pitch and yaw, the mixer */
static int64_t start_cascade_attitude(const PidParams *c, const MpcChannelState *p, Timed *t,
                                      int64_t task) {
    if (!t->has_plan_out) {
        t->attitude_writes = 0; /* no plan yet: the motors hold */
        return t->nothing_ns;
    }
    int64_t age = t->sample_step[task] - t->plan_out_step, last = t->plan_out_rows - 1;
    int64_t row = age < 0 ? 0 : (age > last ? last : age);
    double *out = t->attitude_pending;
    t->applied_row = row;
    t->applied_id = t->plan_out_id;
    finish_solved_step(c, p, t->sample[task], &t->plan_out[4 * row], out);
    int saturated = mix(c, out, &out[4]);
    for (int i = 8; i < COMMAND_VALUES; ++i) {
        out[i] = NAN;
    }
    t->attitude_writes = 1;
    return t->cost_ns[task][saturated];
}

/* The attitude task: the PD's torques for the published setpoint from its own sample, the
 * blend with the MPC channel's input (parallel), the mixer: the command it will write */
/* The async parallel's MPC input at the attitude task's step (ParallelProgram._mpc_input): the
 * plan in use at its age (EventTrigger.replay_at), the equilibrium before the first lands */
static const double *async_mpc_input(MpcChannelState *p, Timed *t, int64_t task) {
    if (!t->has_plan_out) {
        return t->equilibrium_u;
    }
    int64_t age = t->sample_step[task] - t->plan_out_step, last = t->plan_out_rows - 1;
    int64_t row = age < last ? age : last;
    row = row < 0 ? row + t->plan_out_rows : row; /* Python's index from the end */
    p->age_steps = age + 1;
    t->applied_row = row;
    t->applied_id = t->plan_out_id;
    return &t->plan_out[4 * row];
}

static int64_t start_attitude(const PidParams *c, const PidState *s, MpcChannelState *p,
                              Timed *t, int64_t task) {
    if (p != NULL && p->kind == KIND_CASCADE) {
        return start_cascade_attitude(c, p, t, task);
    }
    if (!t->has_position) {
        t->attitude_writes = 0; /* nothing to track yet: the motors hold */
        return t->nothing_ns;
    }
    double u_pid[4], *out = t->attitude_pending;
    pid_setpoint_torques(c, t->position_out, t->sample[task], u_pid);
    if (p == NULL) {
        copy(out, u_pid, 4);
        out[8] = NAN;
    } else {
        const double *u_mpc = t->asynchronous ? async_mpc_input(p, t, task)
                                              : (t->has_mpc ? t->mpc_out : t->equilibrium_u);
        double alpha = t->position_out[SETPOINT_VALUES + 1], keep = 1.0 - alpha;
        for (int i = 0; i < 4; ++i) {
            out[i] = alpha * u_mpc[i] + keep * u_pid[i];
        }
        out[8] = alpha;
    }
    int saturated = mix(c, out, &out[4]);
    out[9] = (s->kp[0] + s->kp[1] + s->kp[2]) / 3.0;
    out[10] = (s->ki[0] + s->ki[1] + s->ki[2]) / 3.0;
    out[11] = (s->kd[0] + s->kd[1] + s->kd[2]) / 3.0;
    t->attitude_writes = 1;
    return t->cost_ns[task][saturated];
}

int64_t start_task(const PidParams *c, PidState *s, MpcChannelState *p, Flight *f, Timed *t,
                   int64_t task) {
    int64_t cost;
    switch (t->kind[task]) {
    case TASK_POSITION:
        cost = start_position(c, s, p, f, t, task);
        break;
    case TASK_MPC:
        cost = start_mpc(p, t, task);
        break;
    default:
        cost = start_attitude(c, s, p, t, task);
    }
    return cost;
}

void finish_task(Timed *t, MpcChannelState *p, int64_t task, int64_t row,
                 int64_t finish_ns) {
    int64_t *job = &t->jobs[row * JOB_FIELDS];
    if (t->kind[task] == TASK_POSITION) {
        copy(t->position_out, t->position_pending, POSITION_VALUES);
        t->has_position = 1;
        if (t->asynchronous && t->position_out[SETPOINT_VALUES + 2] != 0.0) {
            t->request = t->mpc_task; /* the trigger fired: the async MPC is released */
        }
        return;
    }
    if (t->kind[task] == TASK_MPC) {
        if (p->kind == KIND_PARALLEL && !t->asynchronous) {
            copy(t->mpc_out, t->mpc_pending, 4);
            t->has_mpc = 1;
        } else if (p->kind != KIND_MPC) {
            t->plan_out = t->plan_pending;
            t->plan_out_rows = t->plan_pending_rows;
            t->plan_out_step = t->plan_pending_step;
            t->plan_out_id = t->plan_pending_id;
            t->has_plan_out = 1;
            if (t->asynchronous) { /* EventTrigger.adopt */
                p->has_plan = 1;
                p->age_steps = 0;
                p->error_at_solve_m = t->plan_pending_error_m;
                t->adopted += 1;
            }
        }
        if (t->mpc_pending_solved) {
            t->solved = 1;
            t->solve_ms += t->mpc_pending_solve_ms;
            t->solves[t->n_solves++] = finish_ns;
        }
        if (p->kind != KIND_MPC) {
            return;
        }
    }
    if (!t->attitude_writes) { /* the task that writes the motors found nothing to do */
        return;
    }
    if (t->w_queued == t->w_capacity) { /* never with Python's sizes: said, not dropped */
        t->full = 1;
        return;
    }
    int64_t grid = (finish_ns + t->grid_ns - 1) / t->grid_ns; /* the first grid point at or after */
    int64_t at = t->w_queued++;
    t->w_grid[at] = grid;
    t->w_response[at] = grid * t->grid_ns - job[J_RELEASE]; /* from its state's sample */
    copy(&t->w_command[at * COMMAND_VALUES], t->attitude_pending, COMMAND_VALUES);
}
