"""The one-core fixed-priority preemptive scheduler against schedules computed by hand and
against response-time analysis."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadcosim.timing.scheduler import Core, Job, run_periodic
from quadcosim.timing.tasks import TaskDecl, rate_monotonic, response_time_bound_ns

MS = 1_000_000


def _tasks(*period_steps: int):
    decls = [TaskDecl(f"t{i}", p) for i, p in enumerate(period_steps)]
    return rate_monotonic(decls, MS)


def test_a_two_task_schedule_as_computed_by_hand() -> None:
    # t0: T = 2 ms, C = 1 ms; t1: T = 5 ms, C = 2 ms. By hand, t1's first job runs [1, 2),
    # is preempted by t0 at 2, runs [3, 4) and finishes at 4; its second (released at 5) runs
    # [5, 6), is preempted at 6, runs [7, 8).
    tasks = _tasks(2, 5)
    jobs = run_periodic(tasks, {"t0": 1 * MS, "t1": 2 * MS}, 10 * MS)
    t1 = [job for job in jobs if job.task.name == "t1"]
    assert [(j.start_ns, j.finish_ns, j.preemptions) for j in t1] == [
        (1 * MS, 4 * MS, 1),
        (5 * MS, 8 * MS, 1),
    ]
    t0 = [job for job in jobs if job.task.name == "t0"]
    assert [j.response_ns for j in t0] == [1 * MS] * 5
    assert not any(j.missed for j in jobs)


def test_the_core_records_each_segment_and_merges_none_of_two_jobs() -> None:
    tasks = _tasks(2, 5)
    core = Core()
    jobs = {}
    for instant in range(0, 6 * MS, MS):
        for task in tasks:
            if instant % task.period_ns == 0:
                jobs[task.name, instant] = job = Job(task, instant, instant + task.deadline_ns)
                core.release(job)
        core.run_until(
            instant + MS, lambda job: {"t0": MS, "t1": 2 * MS}[job.task.name], lambda job: None
        )
    assert core.segments == [
        ("t0", 0, 0, MS),
        ("t1", 0, MS, 2 * MS),
        ("t0", 2 * MS, 2 * MS, 3 * MS),
        ("t1", 0, 3 * MS, 4 * MS),
        ("t0", 4 * MS, 4 * MS, 5 * MS),
        ("t1", 5 * MS, 5 * MS, 6 * MS),
    ]


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.lists(st.tuples(st.integers(1, 8), st.integers(1, 400)), min_size=1, max_size=4))
def test_worst_case_response_at_the_critical_instant_is_the_analysis_bound(
    task_set: list[tuple[int, int]],
) -> None:
    # Rate-monotonic tasks released together at 0 (the critical instant): each task's
    # simulated worst-case response over the hyperperiod equals R_i = C_i + sum_{j<i}
    # ceil(R_i / T_j) C_j, and a task the analysis says can miss does miss.
    tasks = _tasks(*(period for period, _ in task_set))
    by_name = {f"t{i}": cost * 10_000 for i, (_, cost) in enumerate(task_set)}  # 10 µs units
    costs = [by_name[t.name] for t in tasks]
    periods = [t.period_ns for t in tasks]
    bounds = response_time_bound_ns(costs, periods)
    hyperperiod = 840 * MS  # lcm(1..8)
    jobs = run_periodic(tasks, by_name, hyperperiod)
    for task, bound in zip(tasks, bounds, strict=True):
        mine = [j for j in jobs if j.task is task]
        if bound is None:
            assert mine[0].finish_ns is None or mine[0].missed
            continue
        assert max(j.response_ns for j in mine) == bound
        assert mine[0].response_ns == bound


def test_an_overloaded_core_misses_deadlines_and_counts_them() -> None:
    # U = 0.6 + 0.6 > 1: the low-priority task falls behind, job after job.
    tasks = _tasks(1, 2)
    jobs = run_periodic(tasks, {"t0": 600_000, "t1": 1_200_000}, 20 * MS)
    low = [j for j in jobs if j.task.name == "t1"]
    assert all(j.missed or j.finish_ns is None for j in low)
    assert all(not j.missed for j in jobs if j.task.name == "t0")


def test_a_release_in_the_past_and_a_negative_cost_are_refused() -> None:
    (task,) = _tasks(1)
    core = Core()
    core.run_until(2 * MS, lambda job: 0, lambda job: None)
    with pytest.raises(ValueError, match="before the core's time"):
        core.release(Job(task, MS, 2 * MS))
    core.release(Job(task, 2 * MS, 3 * MS))
    with pytest.raises(ValueError, match="a cost must be an int >= 0"):
        core.run_until(3 * MS, lambda job: -1, lambda job: None)


def _chain_schedule(costs_ns: list[int], requester: int | None, chained: bool, slices: int):
    """Jobs of len(costs_ns) tasks released together at 0 on an idle core (as a period's chain),
    the task `requester` releasing a lowest-priority sporadic job when it finishes, run over
    `slices` 1 ms slices: through run_chain (chained) or release() + run_until. What the core
    did: every job's times and preemptions, and the segments."""
    decls = [TaskDecl(f"t{i}", 10) for i in range(len(costs_ns))] + [TaskDecl("s", 20)]
    tasks = rate_monotonic(decls, MS)
    core = Core()
    jobs = [Job(task, 0, task.deadline_ns) for task in tasks[:-1]]
    made = list(jobs)

    def finish(job: Job) -> None:
        if requester is not None and job.task is tasks[requester]:
            made.append(Job(tasks[-1], job.finish_ns, job.finish_ns + MS))
            core.release(made[-1])

    def start(job: Job) -> int:
        return 700_000 if job.task is tasks[-1] else costs_ns[job.task.priority]

    if chained:
        core.run_chain(jobs, MS, start, finish)
    else:
        for job in jobs:
            core.release(job)
        core.run_until(MS, start, finish)
    for k in range(1, slices):
        core.run_until((k + 1) * MS, start, finish)
    return [(j.task.name, j.start_ns, j.finish_ns, j.preemptions) for j in made], core.segments


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    st.lists(st.integers(0, 600_000), min_size=1, max_size=4),
    st.one_of(st.none(), st.integers(0, 3)),
)
def test_a_chain_runs_as_its_jobs_released_one_by_one(costs_ns, requester) -> None:
    # Chains that finish in the slice, overflow it (0.6 ms each, four in a 1 ms slice), cost
    # nothing or release a job: the same schedule, bit for bit.
    if requester is not None and requester >= len(costs_ns):
        requester = None
    slow = _chain_schedule(costs_ns, requester, chained=False, slices=3)
    assert _chain_schedule(costs_ns, requester, chained=True, slices=3) == slow


def test_a_chain_needs_an_idle_core() -> None:
    task = _tasks(1)[0]
    core = Core()
    core.release(Job(task, 0, MS))
    with pytest.raises(ValueError, match="idle core"):
        core.run_chain([Job(task, 0, MS)], MS, lambda job: 1, lambda job: None)
