/* The timed flight's declarations (timed_step.c, timed_tasks.c): a controller's tasks on one
 * modelled core (timing/executive.py, timing/scheduler.py), their costs as the cost model
 * priced them (in Python: timing/activation_cost.py), the commands waiting for their grid
 * point, and the tallies the timing report and the timeline are built from. The Python side
 * mirrors the structure field for field (scenarios/flight/compiled_timed_types.py). */
#ifndef QUADCOSIM_TIMED_STEP_H
#define QUADCOSIM_TIMED_STEP_H

#include "compiled_step.h"

/* What a task of the table does (controller/task_programs.py, mpc_task_programs.py) */
enum { TASK_POSITION = 0, TASK_MPC = 1, TASK_ATTITUDE = 2 };
#define MAX_TASKS 3
#define STATE_VALUES 12
#define COMMAND_VALUES 12 /* U1..U4, f1..f4 [N], alpha, the mean gains (Kp, Ki, Kd) */
#define POSITION_VALUES (SETPOINT_VALUES + 3) /* the setpoint, |e| [m], alpha, triggered */
/* A row of the job table (-1: not reached) */
enum { J_TASK, J_RELEASE, J_DEADLINE, J_START, J_FINISH, J_PREEMPTIONS, J_COST, JOB_FIELDS };
enum { SEGMENT_FIELDS = 4, SKIP_FIELDS = 2 }; /* task, release, start, end; task, at [ns] */

typedef struct {
    /* the task table, in priority order (0 the highest): each released every period_ns (a
     * whole number of control periods), due a period later */
    int64_t n_tasks, kind[MAX_TASKS], period_ns[MAX_TASKS];
    int64_t sporadic[MAX_TASKS]; /* released by another task's request, not the clock */
    int64_t asynchronous, mpc_task; /* the parallel controller's async MPC, and its task */
    int64_t request; /* the task a finished job requests (-1: none) */
    int64_t cost_ns[MAX_TASKS][2]; /* a task's fixed cost: [the mixer fits, it saturates] */
    int64_t nothing_ns;            /* an activation that found nothing to do */
    int64_t control_period_ns, grid_ns, grid_steps, held_steps;
    int64_t cap; /* the `cap` policy: a solver task's budget (solve_budget_ns) goes to Python */
    int64_t late; /* the `late` policy: a release behind an open job waits in its task's queue */
    int64_t *queue_next, tail[MAX_TASKS]; /* per job: the next of its task's queue (-1) */
    double *waiting; /* per job: its control step and sampled state while it waits */
    double equilibrium_u[4];
    /* the core */
    int64_t now_ns, last; /* last: the job (row) the core ran last, until it finishes; -1 */
    int64_t open[MAX_TASKS]; /* each task's unfinished job (its row), -1: none */
    int64_t remaining_ns[MAX_TASKS], sample_step[MAX_TASKS], last_cost_ns[MAX_TASKS];
    double sample[MAX_TASKS][STATE_VALUES]; /* the state sampled at the open job's release */
    /* the tallies, in arrays Python allocates */
    int64_t *jobs, n_jobs, jobs_capacity;
    int64_t *segments, n_segments, segments_capacity;
    int64_t *skips, n_skips, *solves, n_solves, *responses, n_responses;
    int64_t *start_costs, started; /* (task, cost [ns]) of each job as it started, in order */
    int64_t full; /* a table or the ring was full: the flight stops (never with Python's sizes) */
    /* what the tasks computed (pending) and published (out) */
    double position_pending[POSITION_VALUES], position_out[POSITION_VALUES];
    double mpc_pending[4], mpc_out[4], mpc_pending_solve_ms, attitude_pending[COMMAND_VALUES];
    int64_t has_position, has_mpc, mpc_pending_solved, attitude_writes;
    /* the commands to take effect (a ring), and the one in effect */
    /* (arrays Python allocates, as many as the releases: w_queued queued, w_head taken effect;
     * slice_at and slice_thrusts a slice's changes, one more) */
    int64_t w_head, w_queued, w_capacity, *w_grid, *w_response, *slice_at;
    double *w_command, *slice_thrusts, effect[COMMAND_VALUES];
    int64_t effect_response;
    /* the period */
    int64_t released_step, solved, desktop_ns, period_begin_ns; /* the desktop's clock [ns] */
    int64_t slice_steps, offset, slice_released; /* release instants every slice_steps grid
                                                    steps (a fast attitude task's period) */
    double solve_ms, period_state[STATE_VALUES];
    /* a solve Python does: the task that waits (its sample), and what Python gave */
    int64_t solve_task, solve_ready, solve_cost_ns, solve_budget_ns;
    double solve_given_ms, solve_u[4];
    double solve_command[COMMAND_VALUES]; /* the pure MPC's: its command and rotor thrusts */
    const double *solve_plan; /* the cascade's: the plan's inputs (rows of 4), Python's id */
    int64_t solve_plan_rows, solve_plan_id;
    /* the cascade's plans: solved (pending), in use (out), and the row the attitude applied */
    const double *plan_pending, *plan_out;
    int64_t plan_pending_rows, plan_out_rows, plan_pending_step, plan_out_step;
    int64_t plan_pending_id, plan_out_id, has_plan_out, applied_row, applied_id;
    double solve_error_m, plan_pending_error_m; /* the async parallel's |e| at its state */
    int64_t adopted; /* plans the async parallel's trigger adopted (EventTrigger.adopt) */
} Timed;

/* timed_tasks.c: the cost [ns] of task `task`'s job as it starts (what it computes kept
 * pending); -1: Python must go on (t->solve_task set for a solve; else the controller raises,
 * STOP_PYTHON in f->stop) */
int64_t start_task(const PidParams *c, PidState *s, MpcChannelState *p, Flight *f, Timed *t,
                   int64_t task);
/* timed_tasks.c: the job of `task` finished at finish_ns: publish, queue its command */
void finish_task(Timed *t, MpcChannelState *p, int64_t task, int64_t row,
                 int64_t finish_ns);

#endif
