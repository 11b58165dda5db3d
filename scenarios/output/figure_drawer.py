"""Figures drawn beside the flight: processes started before it import the plotting code while
it flies, then draw the run's figures while this process writes its other files.

A run's figures are FigureJobs (figure_job.py). `FigureDrawer.start()` starts the drawing
processes, as early as the command can (`quadcosim run` starts them before it imports the
flight's modules, so that matplotlib's import overlaps the flight's on the other core). Where
the platform forks and this process runs one thread, one process is forked; it imports the plot
modules and matplotlib (about 0.25 s of CPU), draws a small figure to load Agg and the fonts,
and only then forks the other drawing processes from itself: matplotlib is imported once
however many draw. Elsewhere each is spawned (a fresh interpreter each: about 0.6 s). Until
the data come, the first (before it forks the others) or each spawned one sketches the figures
they would be given if the run drew all of a run's figures (figure_blanks.py: figure, axes,
ticks; the same pixels, built earlier).
`draw_later(jobs)` hands each process its share, split by expected cost so that all end
together; this process draws a share only if it has imported matplotlib already, or has no
drawing process (importing it here would repeat what they did meanwhile). The function it
returns waits until every file is written: the command still exits only after every figure. A
figure is drawn by the same function from the same data whichever process draws it, so its PNG
is the same pixel for pixel. A drawing process that dies leaves its share to this process; an
error in a plot is raised here. The processes end with `close()` (or with this process).
"""

from __future__ import annotations

import gc
import math
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from quadcosim.errors import picklable
from quadcosim.scenarios.output.figure_job import FigureJob
from quadcosim.threads import usable_cores

MAX_PROCESSES = 3
"""At most this many drawing processes: a run has at most eight figures."""


class FigureDrawer:
    """Drawing processes for a run's figures (processes: how many; None: default_processes();
    method: how they start, "fork" or "spawn"; None: start_method()). A `with` starts and
    closes them."""

    def __init__(self, processes: int | None = None, method: str | None = None) -> None:
        if processes is not None and processes < 0:
            raise ValueError(f"processes must be >= 0, got {processes!r}")
        self.method = method or start_method()
        self.processes = processes if processes is not None else default_processes(self.method)
        self._workers: list[tuple[multiprocessing.process.BaseProcess | None, Connection]] = []
        """(the process, or None for one forked by the first; this end of its pipe)"""
        self._drew = False
        """Whether a drawing process was handed figures."""

    def __enter__(self) -> FigureDrawer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self) -> None:
        """Start the drawing processes (they import the plotting code and wait)."""
        if self._workers or not self.processes:
            return
        context = multiprocessing.get_context(self.method)
        sys.stdout.flush()  # a forked child flushes what it inherited when it ends
        sys.stderr.flush()
        forks = self.method == "fork"
        for first in range(1 if forks else self.processes):
            pipes = [context.Pipe() for _ in range(self.processes if forks else 1)]
            # A forked child holds copies of this end too: it closes them, so that it reads
            # the end of its pipe when this process dies.
            inherited = [parent for parent, _ in pipes] if forks else []
            process = context.Process(
                target=_serve,
                args=([child for _, child in pipes], inherited, first, self.processes),
                name="quadcosim-figure-drawer",
                daemon=True,
            )
            process.start()
            for index, (parent, child) in enumerate(pipes):
                child.close()
                self._workers.append((process if index == 0 else None, parent))

    def draw(self, jobs: Sequence[FigureJob]) -> list[Path]:
        """Draw every job, in the drawing processes and here; the paths, in the jobs' order,
        once every figure is written."""
        return self.draw_later(jobs)()

    def draw_later(self, jobs: Sequence[FigureJob]) -> Callable[[], list[Path]]:
        """Hand the drawing processes their shares now; the function returned draws this
        process's share and returns draw's paths once every figure is written (call it once,
        after whatever this process does meanwhile)."""
        drawers = len(self._workers)
        # This process draws a share only if it has matplotlib already: importing it here
        # (0.25 s of CPU) would repeat what the drawing processes did while the flight flew.
        here = "matplotlib.figure" in sys.modules or not drawers
        shares = split_by_cost(jobs, drawers, here)
        sent: list[tuple[Connection, list[int]]] = []
        for (_, connection), share in zip(self._workers, shares[1:], strict=True):
            if share and _send(connection, [jobs[i] for i in share]):
                sent.append((connection, share))
                self._drew = True
            else:
                shares[0] += share  # nothing to send, or it died: drawn here
        return lambda: _finish(jobs, shares[0], sent)

    def close(self) -> None:
        """End the drawing processes (one forked by another ends when its pipe says so or
        closes; the first waits for them). Processes never handed a figure (the command failed
        before its flight ended) are killed rather than waited for: they may be importing."""
        for _, connection in self._workers:
            _send(connection, None)
        for process, connection in self._workers:
            if process is not None:
                if not self._drew:
                    process.kill()
                process.join(timeout=5.0)
                if process.is_alive():
                    process.kill()
                    process.join()
            connection.close()
        self._workers.clear()


def _finish(
    jobs: Sequence[FigureJob], here: list[int], sent: list[tuple[Connection, list[int]]]
) -> list[Path]:
    """Draw this process's share, then wait for each drawing process's answer."""
    paths: dict[int, Path] = {i: jobs[i].draw() for i in here}
    error: BaseException | None = None
    for connection, share in sent:
        try:
            answer = connection.recv()
        except (EOFError, OSError):  # it died while drawing: its share is drawn here
            answer = [jobs[i].draw() for i in share]
        if isinstance(answer, BaseException):
            error = error or answer
            continue
        paths.update(zip(share, answer, strict=True))
    if error is not None:
        raise error
    return [paths[i] for i in range(len(jobs))]


def default_processes(method: str) -> int:
    """Forked: one per usable core, at most MAX_PROCESSES (the others are forked from the first
    once it has imported matplotlib, so another costs a fork, not an import: about 0.1 s of CPU
    in copied pages, against half of the drawing when a core is free; docs/benchmarks.md).
    Spawned: idle_cores() (each imports matplotlib itself)."""
    if method == "fork":
        return max(1, min(MAX_PROCESSES, usable_cores()))
    return idle_cores()


def idle_cores() -> int:
    """The cores no one else keeps busy (usable cores less the 1-minute load average, rounded),
    at least 1 and at most MAX_PROCESSES: this process only waits for them after the flight. A
    second spawned drawing process imports matplotlib a second time (0.25 s of CPU): on a
    machine whose cores are busy that is a loss, on an idle one it halves the drawing."""
    idle = round(usable_cores() - os.getloadavg()[0])
    return max(1, min(MAX_PROCESSES, idle))


def start_method() -> str:
    """ "fork" where there is one and this process runs one thread (a forked child then shares
    the modules this process imported: only matplotlib is left to import), else "spawn"."""
    if "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1:
        return "fork"
    return "spawn"


def split_by_cost(jobs: Sequence[FigureJob], processes: int, here: bool) -> list[list[int]]:
    """The jobs' indices for this process (first; none unless `here`) and each drawing
    process: the costliest job first to whichever share is the cheapest so far."""
    loads = [0.0 if here else math.inf] + [0.0] * processes
    shares: list[list[int]] = [[] for _ in loads]
    for index in sorted(range(len(jobs)), key=lambda i: -jobs[i].cost):
        least = min(range(len(loads)), key=loads.__getitem__)
        shares[least].append(index)
        loads[least] += jobs[index].cost
    return [sorted(share) for share in shares]


def _send(connection: Connection, message: Any) -> bool:
    try:
        connection.send(message)
    except OSError:
        return False
    return True


# ---- in a drawing process --------------------------------------------------------------------
def _serve(
    connections: list[Connection], inherited: list[Connection], first: int, processes: int
) -> None:
    """Close the parent's ends `inherited` by the fork, import the plotting code, fork a
    drawing process for each connection but the first (they share the import), then serve
    this process's own. Before forking, it sketches the figures of all of them (drawing
    processes first .. first + len(connections) - 1 of `processes`) until data come: while
    the command flies, one process sketches on the core the flight leaves, and each forked
    one inherits its share."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the parent's to handle
    for connection in inherited:
        connection.close()
    # The imports are the point (the timing figures' modules come with a job that needs them).
    import quadcosim.scenarios.output.plots  # noqa: F401

    _warm_up()
    # What is imported now lives as long as the process: frozen, the collector neither scans
    # it nor writes to it (a forked drawing process then copies fewer pages). Collecting is
    # left to _answer, between lists of jobs: while drawing, the collector took 16 % of a run's
    # figures' CPU, for 2.5 MB of memory left to the end of the list.
    gc.freeze()
    gc.disable()
    blanks = _sketch(first, processes, connections)
    children = []
    for index, connection in enumerate(connections[1:], start=1):
        try:
            pid = os.fork()
        except OSError:  # this one's parent then sees its pipe closed: it draws that share
            connection.close()
            continue
        if pid == 0:  # the new process holds only its own pipe: a dead one reads as closed
            for other in connections[:index] + connections[index + 1 :]:
                other.close()
            try:
                _answer(connection, blanks)
            finally:
                os._exit(0)
        children.append(pid)
        connection.close()
    _answer(connections[0], blanks)
    for pid in children:
        os.waitpid(pid, 0)


def _sketch(first: int, processes: int, connections: list[Connection]) -> dict[Any, Any]:
    """The figures drawing processes first .. first + len(connections) - 1 of `processes`
    would draw if a run drew all of them (split as draw_later splits), sketched until data
    come on any of `connections` (figure_blanks.py); one of each share in turn, so that each
    has some if the data come early."""
    from quadcosim.scenarios.output import figure_blanks

    shares = split_by_cost(figure_blanks.sketch_jobs(), processes, here=False)
    mine = shares[1 + first : 1 + first + len(connections)]
    turns = [share[i] for i in range(max(map(len, mine))) for share in mine if i < len(share)]
    return figure_blanks.sketch(turns, connections)


def _answer(connection: Connection, blanks: dict[Any, Any]) -> None:
    """Draw each list of jobs received, answering with their paths (or the error one raised),
    until None or the parent going away; the garbage of one list is collected when the next
    arrives. blanks: figures sketched for the first list (plot -> blank), each used once."""
    drawn = False
    try:
        while (jobs := connection.recv()) is not None:
            if drawn:
                gc.collect()  # the figures of the list before (a run sends one list)
            drawn = True
            try:
                answer: Any = [job.draw(blanks.pop(job.plot, None)) for job in jobs]
            except Exception as error:  # noqa: BLE001 - raised in the parent
                answer = picklable(error)
            connection.send(answer)
    except EOFError:
        pass  # the parent went away


def _warm_up() -> None:
    """Render a small figure with text (loads Agg, the font and the 3-D axes once)."""
    import io

    from matplotlib.figure import Figure

    figure = Figure(figsize=(1.0, 1.0), dpi=20)
    figure.add_subplot(projection="3d").set_title("warm")
    figure.savefig(io.BytesIO(), format="png")
