/* The compiled step on a flight computer (docs/scheduling.md, "The compiled step"): per control
 * period the executive's releases (timing/executive.py Executive.period), the fixed-priority
 * preemptive core to the period's end (timing/scheduler.py Core.run_until), each command
 * queued for the first grid point at or after its job's completion, the plant stepped on the
 * grid with the thrusts changing there (scenarios/flight/simulate.py _step_grid), the record's
 * row and the divergence bound. Driven by scenarios/flight/compiled_timed.py, which prices the
 * tasks' work with the cost model and solves the parallel controller's QPs. */
#include <math.h>

#include "timed_step.h"

/* Executive._release: a job of `task` released at at_ns on the state of step k, due a period
 * later, or (its last job unfinished: the skip and cap policies) the release skipped */
static void release(Timed *t, int64_t task, int64_t at_ns, int64_t k, const double *state) {
    if (t->n_jobs + t->n_skips == t->jobs_capacity) { /* skips share the releases' room */
        t->full = 1;
        return;
    }
    if (t->open[task] >= 0 && !t->late) {
        int64_t *skip = &t->skips[t->n_skips++ * SKIP_FIELDS];
        skip[0] = task;
        skip[1] = at_ns;
        return;
    }
    int64_t row = t->n_jobs++, *job = &t->jobs[row * JOB_FIELDS];
    job[J_TASK] = task;
    job[J_RELEASE] = at_ns;
    job[J_DEADLINE] = at_ns + t->period_ns[task];
    job[J_START] = job[J_FINISH] = job[J_COST] = -1;
    job[J_PREEMPTIONS] = 0;
    if (t->open[task] >= 0) { /* late: it waits behind its task's open jobs */
        double *waiting = &t->waiting[row * (1 + STATE_VALUES)];
        waiting[0] = (double)k;
        for (int i = 0; i < STATE_VALUES; ++i) {
            waiting[1 + i] = state[i];
        }
        t->queue_next[t->tail[task]] = row;
        t->tail[task] = row;
        return;
    }
    t->open[task] = t->tail[task] = row;
    t->sample_step[task] = k;
    for (int i = 0; i < STATE_VALUES; ++i) {
        t->sample[task][i] = state[i];
    }
}

/* The late policy's next job of `task` after its open one `row` finished, its sample loaded */
static void next_in_queue(Timed *t, int64_t task, int64_t row) {
    int64_t next = t->late ? t->queue_next[row] : -1;
    t->open[task] = next;
    if (next >= 0) {
        const double *waiting = &t->waiting[next * (1 + STATE_VALUES)];
        t->sample_step[task] = (int64_t)waiting[0];
        for (int i = 0; i < STATE_VALUES; ++i) {
            t->sample[task][i] = waiting[1 + i];
        }
    }
}

/* Core._segment: the core ran `task`'s job released at release_ns over [start, end) */
static void segment(Timed *t, int64_t task, int64_t release_ns, int64_t start, int64_t end) {
    if (end <= start) {
        return;
    }
    if (t->n_segments > 0) {
        int64_t *last = &t->segments[(t->n_segments - 1) * SEGMENT_FIELDS];
        if (last[3] == start && last[1] == release_ns && last[0] == task) {
            last[3] = end; /* the same job, run on */
            return;
        }
    }
    if (t->n_segments == t->segments_capacity) {
        t->full = 1;
        return;
    }
    int64_t *row = &t->segments[t->n_segments++ * SEGMENT_FIELDS];
    row[0] = task;
    row[1] = release_ns;
    row[2] = start;
    row[3] = end;
}

/* Core.run_until(until_ns): the highest-priority open job runs, each job's cost known when it
 * first gets the core; 0 where a job waits for Python (the core's time kept), else 1 */
static int run_until(const PidParams *c, PidState *s, MpcChannelState *p, Flight *f, Timed *t,
                     int64_t until_ns) {
    int64_t now = t->now_ns;
    while (now < until_ns) {
        int64_t task = 0;
        while (task < t->n_tasks && t->open[task] < 0) {
            ++task;
        }
        if (task == t->n_tasks) {
            break;
        }
        int64_t row = t->open[task], *job = &t->jobs[row * JOB_FIELDS];
        if (job[J_COST] < 0) {
            if (job[J_START] < 0) {
                job[J_START] = now;
            }
            int64_t cost = start_task(c, s, p, f, t, task);
            if (cost < 0) {
                t->now_ns = now;
                return 0;
            }
            job[J_COST] = t->remaining_ns[task] = t->last_cost_ns[task] = cost;
            t->start_costs[2 * t->started] = task;
            t->start_costs[2 * t->started++ + 1] = cost;
        }
        if (t->last >= 0 && t->last != row) {
            t->jobs[t->last * JOB_FIELDS + J_PREEMPTIONS] += 1;
        }
        if (t->remaining_ns[task] > until_ns - now) { /* runs until the next release */
            segment(t, task, job[J_RELEASE], now, until_ns);
            t->remaining_ns[task] -= until_ns - now;
            t->last = row;
            now = until_ns;
            break;
        }
        int64_t end = now + t->remaining_ns[task];
        segment(t, task, job[J_RELEASE], now, end);
        t->remaining_ns[task] = 0;
        job[J_FINISH] = now = end;
        t->last = -1;
        int64_t finished_step = t->sample_step[task];
        double finished_sample[STATE_VALUES];
        for (int i = 0; i < STATE_VALUES; ++i) {
            finished_sample[i] = t->sample[task][i];
        }
        next_in_queue(t, task, row);
        finish_task(t, p, task, row, end);
        if (t->request >= 0) { /* released at the finish, on the requester's sample */
            int64_t requested = t->request;
            t->request = -1;
            release(t, requested, end, finished_step, finished_sample);
        }
    }
    t->now_ns = now > until_ns ? now : until_ns;
    return 1;
}

/* One run of held thrusts: `steps` grid steps, in one doStep where the FMU takes them so */
static int held_run(Flight *f, const Timed *t, const double *rotors, const double *wind,
                    int64_t steps, int read) {
    if (t->held_steps) {
        return plant_step(f, rotors, wind, steps, read);
    }
    for (int64_t i = 0; i < steps; ++i) {
        int failed = plant_step(f, rotors, wind, 1, 1);
        if (failed) {
            return failed;
        }
    }
    return 0;
}

/* The commands taking effect in grid steps [first + offset, first + stop) of step k's period
 * (Executive._slice's changes), then the plant's grid steps over them (_step_grid): 0, or the
 * failed FMI function */
static int step_slice(Flight *f, Timed *t, int64_t k, int64_t offset, int64_t stop) {
    int64_t first = k * t->grid_steps, end = first + stop, *at = t->slice_at, n = 0;
    double *thrusts = t->slice_thrusts;
    int64_t waiting = t->w_queued - t->w_head;
    if (!(waiting && t->w_grid[t->w_head] <= first + offset)) { /* the thrusts held */
        at[0] = offset;
        for (int i = 0; i < 4; ++i) {
            thrusts[i] = t->effect[4 + i];
        }
        n = 1;
    }
    while (t->w_head < t->w_queued && t->w_grid[t->w_head] < end) {
        int64_t h = t->w_head++;
        at[n] = t->w_grid[h] - first;
        for (int i = 0; i < COMMAND_VALUES; ++i) {
            t->effect[i] = t->w_command[h * COMMAND_VALUES + i];
        }
        for (int i = 0; i < 4; ++i) {
            thrusts[4 * n + i] = t->effect[4 + i];
        }
        t->effect_response = t->w_response[h];
        t->responses[t->n_responses++] = t->w_response[h];
        ++n;
    }
    const double *wind = &f->wind[3 * k];
    int64_t from = offset;
    if (k == 0 && offset == 0) { /* the flight's first grid step alone (a plant that refuses it:
                                  * Python says) */
        int failed = plant_step(f, thrusts, wind, 1, 1);
        if (failed) {
            return failed;
        }
        from = 1;
    }
    for (int64_t i = 0; i < n; ++i) {
        int64_t until = i + 1 < n ? at[i + 1] : stop;
        int64_t held = until - (at[i] > from ? at[i] : from);
        if (held > 0) {
            int failed = held_run(f, t, &thrusts[4 * i], wind, held, i == n - 1);
            if (failed) {
                return failed;
            }
        }
    }
    return 0;
}

/* The record's row of step k: the state sampled at t_k, the command in effect at the period's
 * end, whether a solve completed in it, the desktop time, the command's response time */
static void record_row(const PidParams *c, Flight *f, const Timed *t, int64_t k) {
    const double *wind = &f->wind[3 * k], *e = t->effect, *state = t->period_state;
    double *row = f->table + k * f->width;
    const int64_t *col = f->offset;
    row[col[COL_TIME]] = (double)k * c->control_period_s;
    for (int i = 0; i < STATE_VALUES; ++i) {
        row[col[COL_POSITION + i / 3] + i % 3] = state[i];
    }
    for (int i = 0; i < 3; ++i) {
        row[col[COL_REFERENCE] + i] = f->reference.ref_position[3 * k + i];
        row[col[COL_REF_VELOCITY] + i] = f->reference.ref_velocity[3 * k + i];
        row[col[COL_WIND] + i] = wind[i];
        row[col[COL_GAINS] + i] = e[9 + i];
    }
    for (int i = 0; i < 4; ++i) {
        row[col[COL_THRUST_TORQUE] + i] = e[i];
        row[col[COL_ROTORS] + i] = e[4 + i];
    }
    row[col[COL_ALPHA]] = e[8];
    f->triggered[k] = (unsigned char)t->solved;
    row[col[COL_SOLVE_MS]] = t->solve_ms;
    row[col[COL_CONTROLLER_MS]] = (double)t->desktop_ns / 1e6;
    row[col[COL_RESPONSE_MS]] = t->effect_response < 0 ? NAN : (double)t->effect_response / 1e6;
}

/* Executive.period and resume: the tasks due at grid offset t->offset of step k's period
 * released on the state sampled there (t_k's at offset 0), the core run to the next release
 * instant, the plant stepped to it; 0 where the core waits for Python or the plant refused
 * (f->stop says which), else 1 once the period is flown */
static int fly_period(const PidParams *c, PidState *s, MpcChannelState *p, Flight *f, Timed *t,
                      int64_t k) {
    while (t->offset < t->grid_steps) {
        int64_t offset = t->offset, stop = offset + t->slice_steps;
        stop = stop < t->grid_steps ? stop : t->grid_steps;
        int64_t first = k * t->grid_steps;
        if (!t->slice_released) {
            double sampled[STATE_VALUES];
            const double *state = t->period_state;
            if (offset > 0) { /* a fast attitude task's release within the period */
                state_of(f, sampled);
                state = sampled;
            }
            int64_t at_ns = (first + offset) * t->grid_ns;
            for (int64_t task = 0; task < t->n_tasks; ++task) {
                if (!t->sporadic[task] && at_ns % t->period_ns[task] == 0) { /* due now */
                    release(t, task, at_ns, k, state);
                }
            }
            t->slice_released = 1;
        }
        if (!run_until(c, s, p, f, t, (first + stop) * t->grid_ns) || t->full) {
            f->stop = f->stop == STOP_DONE && !t->full ? STOP_SOLVE : STOP_PYTHON;
            return 0;
        }
        int failed = step_slice(f, t, k, offset, stop);
        if (failed) {
            return step_flown(f, k, failed);
        }
        t->offset = stop;
        t->slice_released = 0;
    }
    return 1;
}

/* Fly control steps start..stop-1 on the flight computer `t` (the pid controller, p NULL, or
 * the parallel one): f->stop says why it stopped (STOP_SOLVE: Python solves t->solve_task's
 * QP and calls again with t->solve_ready; STOP_PYTHON: the controller raises there, or t->full),
 * f->completed_steps counts the steps flown. */
EXPORT void fly_timed(const PidParams *c, PidState *s, MpcChannelState *p, Flight *f, Timed *t,
                      int64_t start, int64_t stop) {
    f->stop = STOP_DONE;
    for (int64_t k = start; k < stop; ++k) {
        if (t->released_step != k) { /* the period's start: the state sampled at t_k */
            t->period_begin_ns = now_ns();
            state_of(f, t->period_state);
            t->solved = 0;
            t->solve_ms = 0.0;
            t->offset = t->slice_released = 0;
            t->released_step = k;
        }
        if (!fly_period(c, s, p, f, t, k)) {
            return;
        }
        t->desktop_ns = now_ns() - t->period_begin_ns; /* the tasks and the core, solves too */
        record_row(c, f, t, k);
        if (!step_flown(f, k, 0)) {
            return;
        }
    }
}

/* sizeof(Timed), for the check that compiled_timed_types.py mirrors it */
EXPORT size_t timed_size(void) { return sizeof(Timed); }
