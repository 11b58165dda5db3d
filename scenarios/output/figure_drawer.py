"""Figures drawn beside the flight: processes started before it import the plotting code while
it flies, then draw the run's figures while this process writes its other files.

A run's figures are FigureJobs (figure_job.py). `FigureDrawer.start()` starts the drawing
processes before the flight, forked where the platform forks and this process runs one thread
(they then share the modules imported already: matplotlib, about 0.3 s of CPU here, is all they
import), else spawned (a fresh interpreter: about 0.6 s). Each imports the plot modules, draws
a small figure to load Agg and the fonts, and waits. `draw_later(jobs)` hands each process its
share, split by expected cost so that all end together; this process draws a share only if it
has imported matplotlib already, or has no drawing process (importing it here would repeat
what they did meanwhile). The function it returns waits until every file is written: the
command still exits only after every figure. A figure is drawn by the same function from the
same data whichever process draws it, so its PNG is the same pixel for pixel. A drawing
process that dies leaves its share to this process; an error in a plot is raised here. The
processes are daemons that end with `close()` (or with this process).
"""

from __future__ import annotations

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
    """Drawing processes for a run's figures (processes: how many; None: idle_cores();
    method: how they start, "fork" or "spawn"; None: start_method()). A `with` starts and
    closes them."""

    def __init__(self, processes: int | None = None, method: str | None = None) -> None:
        if processes is not None and processes < 0:
            raise ValueError(f"processes must be >= 0, got {processes!r}")
        self.processes = processes if processes is not None else idle_cores()
        self.method = method
        self._workers: list[tuple[multiprocessing.process.BaseProcess, Connection]] = []

    def __enter__(self) -> FigureDrawer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self) -> None:
        """Start the drawing processes (they import the plotting code and wait)."""
        context = multiprocessing.get_context(self.method or start_method())
        sys.stdout.flush()  # a forked child flushes what it inherited when it ends
        sys.stderr.flush()
        for _ in range(self.processes - len(self._workers)):
            parent, child = context.Pipe()
            process = context.Process(
                target=_serve, args=(child,), name="quadcosim-figure-drawer", daemon=True
            )
            process.start()
            child.close()
            self._workers.append((process, parent))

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
            else:
                shares[0] += share  # nothing to send, or it died: drawn here
        return lambda: _finish(jobs, shares[0], sent)

    def close(self) -> None:
        """End the drawing processes."""
        for process, connection in self._workers:
            _send(connection, None)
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


def idle_cores() -> int:
    """The cores no one else keeps busy (usable cores less the 1-minute load average, rounded),
    at least 1 and at most MAX_PROCESSES: this process only waits for them after the flight. A
    second drawing process imports matplotlib a second time (0.25 s of CPU): on a machine whose
    cores are busy that is a loss, on an idle one it halves the drawing."""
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
def _serve(connection: Connection) -> None:
    """Import the plotting code, then draw each list of jobs received, answering with their
    paths (or the error one raised), until None or the parent going away."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the parent's to handle
    import quadcosim.scenarios.output.plots  # noqa: F401 - the imports are the point
    import quadcosim.scenarios.output.timing_plots  # noqa: F401

    _warm_up()
    try:
        while (jobs := connection.recv()) is not None:
            try:
                answer: Any = [job.draw() for job in jobs]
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
