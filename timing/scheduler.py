"""A fixed-priority preemptive scheduler on one core, in exact integer nanoseconds.

The scheduler owns time. A `Job` is one activation of a task: released at `release_ns`, due at
`deadline_ns`, its cost known when it first runs (`start` returns it: the work a job does,
and so what it costs, depends on what it reads when it starts). `Core.run_until(t)` runs the
ready jobs from the core's time to t, always the highest-priority one (the lowest priority
number; ties: the earlier release, then the earlier release call), preempting a lower one when
a higher one is released; `finish` is called as each job completes (it may release jobs at that
instant: a task's request for another). Between calls the caller releases the jobs due at the
next instant. Nothing here reads a clock or sleeps; the same releases and costs give the same
schedule, bit for bit.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from quadcosim.timing.tasks import Task


@dataclass(eq=False, slots=True)
class Job:
    """One activation of `task`: released at release_ns, due at deadline_ns [ns].

    Set as it runs: cost_ns (from the start callback), start_ns (first dispatch), finish_ns,
    preemptions (times a higher-priority job took the core from it). `sample` is the caller's
    (what the activation reads: the state sampled at its release)."""

    task: Task
    release_ns: int
    deadline_ns: int
    sample: Any = None
    result: Any = None
    """The caller's: what the activation gave when it ran."""
    cost_ns: int | None = None
    start_ns: int | None = None
    finish_ns: int | None = None
    preemptions: int = 0
    remaining_ns: int = field(default=0, repr=False)

    @property
    def response_ns(self) -> int | None:
        """finish - release [ns], None while unfinished."""
        return None if self.finish_ns is None else self.finish_ns - self.release_ns

    @property
    def missed(self) -> bool:
        """Whether it finished after its deadline (unfinished jobs: see Core.unfinished)."""
        return self.finish_ns is not None and self.finish_ns > self.deadline_ns


Segment = tuple[str, int, int, int]
"""(task name, release_ns, start_ns, end_ns): the core ran that task's job released at
release_ns over [start, end)."""


class Core:
    """One core running released jobs by fixed priority, preemptively (module doc).

    keep_segments: record every execution segment (for the timeline figure)."""

    def __init__(self, keep_segments: bool = True) -> None:
        self.keep_segments = keep_segments
        self.reset()

    def reset(self) -> None:
        self.now_ns = 0
        self.segments: list[Segment] = []
        self._ready: list[tuple[int, int, int, Job]] = []
        self._count = 0
        self._last: Job | None = None
        """The job the core ran last, until it finishes (a different pick preempts it)."""

    def adopt(self, now_ns: int, segments: list[Segment], unfinished: list[Job]) -> None:
        """Take the state of a core another implementation ran (the compiled step's,
        timing/executive.py Executive.adopt): its time, its segments, its unfinished jobs."""
        self.reset()
        self.now_ns, self.segments = now_ns, segments
        for job in unfinished:
            self._count += 1
            heapq.heappush(self._ready, (job.task.priority, job.release_ns, self._count, job))

    def release(self, job: Job) -> None:
        """Make `job` ready (its release must not lie in the core's past)."""
        if job.release_ns < self.now_ns:
            raise ValueError(
                f"task {job.task.name!r} released at {job.release_ns} ns, before the core's "
                f"time {self.now_ns} ns"
            )
        self._count += 1
        heapq.heappush(self._ready, (job.task.priority, job.release_ns, self._count, job))

    @property
    def busy(self) -> bool:
        """Whether any released job is unfinished."""
        return bool(self._ready)

    def unfinished(self) -> list[Job]:
        """The released jobs not yet finished, highest priority first."""
        return [entry[3] for entry in sorted(self._ready)]

    def run_until(
        self,
        until_ns: int,
        start: Callable[[Job], int],
        finish: Callable[[Job], None],
    ) -> None:
        """Run the ready jobs from now to until_ns (module doc); `start(job)` returns the cost
        [ns, >= 0] of a job when it first runs (its start_ns already set), `finish(job)` is
        told of each completion."""
        ready = self._ready
        now = self.now_ns
        while ready and now < until_ns:
            job = ready[0][3]
            if job.start_ns is None:
                job.start_ns = now
                job.cost_ns = job.remaining_ns = _checked(job, start(job))
            last = self._last
            if last is not None and last is not job:
                last.preemptions += 1
            if job.remaining_ns > until_ns - now:  # runs until the next release, unfinished
                self._segment(job, now, until_ns)
                job.remaining_ns -= until_ns - now
                self._last = job
                now = until_ns
                break
            end = now + job.remaining_ns
            self._segment(job, now, end)
            job.remaining_ns = 0
            job.finish_ns = now = end
            heapq.heappop(ready)
            self._last = None
            self.now_ns = now
            finish(job)  # may release jobs at `now`
        self.now_ns = max(now, until_ns)

    def run_chain(
        self,
        jobs: list[Job],
        until_ns: int,
        start: Callable[[Job], int],
        finish: Callable[[Job], None],
    ) -> None:
        """As release(job) for each of `jobs` (released now, on an idle core, in priority
        order) and then run_until(until_ns), bit for bit; but while each job finishes before
        until_ns and releases nothing, without the queue (a periodic chain's usual period)."""
        if self._ready:
            raise ValueError("run_chain needs an idle core")
        now, done = self.now_ns, 0
        for job in jobs:
            if self._ready or now >= until_ns:  # a finish released a job, or time is up
                break
            job.start_ns = now
            job.cost_ns = cost = _checked(job, start(job))
            end = now + cost
            if end > until_ns:
                job.remaining_ns = cost
                break
            self._segment(job, now, end)
            job.finish_ns = now = self.now_ns = end
            finish(job)
            done += 1
        if done == len(jobs) and not self._ready:
            self.now_ns = max(now, until_ns)
            return
        for job in jobs[done:]:  # the rest the general way, queued as release() queues
            self._count += 1
            heapq.heappush(self._ready, (job.task.priority, job.release_ns, self._count, job))
        self.run_until(until_ns, start, finish)

    def _segment(self, job: Job, start_ns: int, end_ns: int) -> None:
        if self.keep_segments and end_ns > start_ns:
            segments = self.segments
            name, release = job.task.name, job.release_ns
            if segments:
                last_name, last_release, last_start, last_end = segments[-1]
                if last_end == start_ns and last_release == release and last_name == name:
                    segments[-1] = (name, release, last_start, end_ns)  # the same job, run on
                    return
            segments.append((name, release, start_ns, end_ns))


def _checked(job: Job, cost: object) -> int:
    """A job's cost as start() gave it: an int >= 0 [ns], else ValueError naming the task."""
    if not (isinstance(cost, int) and cost >= 0):
        raise ValueError(f"task {job.task.name!r}: a cost must be an int >= 0 ns, got {cost!r}")
    return cost


def run_periodic(tasks: tuple[Task, ...], costs_ns: dict[str, int], horizon_ns: int) -> list[Job]:
    """Every job of `tasks` released at k * period (all at 0: the critical instant) up to
    horizon_ns, each costing costs_ns[name], run to horizon_ns; the jobs in release order.
    (The scheduler alone, for checks against response-time analysis.)"""
    core = Core()
    jobs: list[Job] = []
    instants = sorted({k for t in tasks for k in range(0, horizon_ns, t.period_ns)})
    for i, instant in enumerate(instants):
        for task in tasks:
            if instant % task.period_ns == 0:
                job = Job(task, instant, instant + task.deadline_ns)
                jobs.append(job)
                core.release(job)
        until = instants[i + 1] if i + 1 < len(instants) else horizon_ns
        core.run_until(until, lambda job: costs_ns[job.task.name], lambda job: None)
    return jobs
