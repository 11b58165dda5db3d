"""The link in-process: a seeded, deterministic delay, jitter and loss of the controller's commands.

Counted in whole control steps, so a campaign can sweep latency at full speed and bit-repeatably
(docs/campaigns.md, "Link impairment in-process"). At step k the controller computes command k
from the state of step k, as without a link; command k then *arrives* at step

    a_k = k + max(delay_steps + j_k, 0),   j_k uniform in {-jitter_steps, ..., +jitter_steps},

or never, with probability `loss`. The command applied at step k is the newest one (highest
index) that has arrived by step k; when nothing newer has arrived the last applied one is held
(zero-order hold), so an overtaken or lost command is never applied. Command 0 is always applied
at step 0: the UDP link's startup hold does the same (real time starts at the first answer), so
steps 0 .. delay_steps fly command 0 and the vehicle never sees a command nobody computed.

This is what the UDP path does with the impairment relay (link/relay/impairment.py) at a
round-trip delay of delay_steps control periods: real time applies the newest answer that has
arrived by the step's deadline, and holds the previous one otherwise. j_k and the loss of
command k are a pure function of (seed, k), drawn in blocks of BLOCK_STEPS steps, so a flight
is the same whatever else the process flew before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadcosim.contract import ActuatorOutput, Command
from quadcosim.errors import InputError
from quadcosim.limits import Limit

MAX_STEPS = 100
LINK_LIMITS: dict[str, Limit] = {
    "delay_steps": Limit(0.0, MAX_STEPS, "steps"),
    "jitter_steps": Limit(0.0, MAX_STEPS, "steps"),
    "loss": Limit(0.0, 1.0),
}
"""The valid range of every LinkModel field a campaign may vary (as link.<field>)."""
INTEGER_FIELDS = ("delay_steps", "jitter_steps")
BLOCK_STEPS = 1024
"""Decisions are drawn for this many consecutive commands at a time (the values do not depend
on it: block b is seeded with (seed, b))."""
SEED_TAG = 0x4C494E4B  # "LINK": keeps these draws apart from every other seeded stream


@dataclass(frozen=True)
class LinkModel:
    """An impaired link between the simulator and an in-process controller.

    delay_steps: whole control steps between the state a command was computed from and the step
    it acts on (0: it acts on the same step, as in lockstep); jitter_steps: each command's delay
    varies uniformly by up to this many steps either way (clipped at 0); loss: probability that a
    command never arrives (the previous one stays applied); seed: of the jitter and loss draws.
    """

    delay_steps: int = 0
    jitter_steps: int = 0
    loss: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in INTEGER_FIELDS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer):
                raise InputError(f"LinkModel.{name} must be a whole number of steps, got {value!r}")
        for name, limit in LINK_LIMITS.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.number):
                raise InputError(f"LinkModel.{name} must be a number, got {value!r}")
            if (rule := limit.violation(float(value))) is not None:
                raise InputError(f"LinkModel.{name} {rule}, got {value!r}")
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise InputError(f"LinkModel.seed must be an integer >= 0, got {seed!r}")
        object.__setattr__(self, "delay_steps", int(self.delay_steps))
        object.__setattr__(self, "jitter_steps", int(self.jitter_steps))
        object.__setattr__(self, "loss", float(self.loss))
        object.__setattr__(self, "seed", int(seed))

    @property
    def impaired(self) -> bool:
        """Whether the link changes anything (False: commands act on the step they were made)."""
        return bool(self.delay_steps or self.jitter_steps or self.loss)

    def computes(self, step: int) -> bool:
        """The controller computes a command from every step's state."""
        return True

    def arrivals(self, first: int, count: int) -> np.ndarray:
        """The arrival step of commands first .. first+count-1 (int64; -1: lost). Command 0
        always arrives at step 0 (the startup hold)."""
        out = np.empty(count, dtype=np.int64)
        done = 0
        while done < count:
            step = first + done
            block, offset = divmod(step, BLOCK_STEPS)
            arrival = self._block(block)
            take = min(BLOCK_STEPS - offset, count - done)
            out[done : done + take] = arrival[offset : offset + take]
            done += take
        return out

    def _block(self, block: int) -> np.ndarray:
        rng = np.random.default_rng([SEED_TAG, self.seed, block])
        u_jitter, u_loss = rng.random(BLOCK_STEPS), rng.random(BLOCK_STEPS)
        steps = block * BLOCK_STEPS + np.arange(BLOCK_STEPS, dtype=np.int64)
        width = 2 * self.jitter_steps + 1
        jitter = np.minimum(np.floor(u_jitter * width).astype(np.int64), width - 1)
        age = np.maximum(self.delay_steps - self.jitter_steps + jitter, 0)
        arrival = np.where(u_loss < self.loss, -1, steps + age)
        if block == 0:
            arrival[0] = 0
        return arrival


@dataclass(frozen=True)
class RecordedLink:
    """The link one flight had, replayed: command k arrives at arrival_steps[k] (-1: never
    applied), and the controller computes only at the steps in computed_steps (a state the
    real controller skipped for a newer one is skipped here too). Made from a real-time
    flight (`from_applied`), an in-process flight flies its schedule bit-repeatably: what is
    left between the two is the wire's float32 rounding."""

    arrival_steps: tuple[int, ...]
    computed_steps: frozenset[int]
    impaired = True

    @classmethod
    def from_applied(
        cls, applied_steps: list[int] | np.ndarray, computed_steps: list[int] | np.ndarray
    ) -> RecordedLink:
        """applied_steps[k]: the step whose state the command applied at step k was computed
        from; computed_steps: the steps whose state the controller answered. A command arrives
        where it was first applied; one never applied never arrives."""
        applied = np.asarray(applied_steps, dtype=np.int64)
        if applied.size == 0 or applied[0] != 0 or np.any(np.diff(applied) < 0):
            raise InputError(
                "RecordedLink: the applied commands must start with command 0 and never go "
                f"back, got {applied[:10].tolist()}..."
            )
        early = np.flatnonzero(applied > np.arange(applied.size))
        if early.size:
            raise InputError(
                f"RecordedLink: step {early[0]} applies the command of step "
                f"{applied[early[0]]}, whose state was not sampled yet"
            )
        computed = frozenset(int(k) for k in computed_steps)
        missing = set(applied.tolist()) - computed
        if missing:
            raise InputError(
                f"RecordedLink: commands applied but never computed: {sorted(missing)}"
            )
        arrival = np.full(applied.size, -1, dtype=np.int64)
        first = np.flatnonzero(np.r_[True, np.diff(applied) > 0])
        arrival[applied[first]] = first
        return cls(tuple(int(a) for a in arrival), computed)

    def computes(self, step: int) -> bool:
        """Whether the controller computes a command from the state of `step`."""
        return step in self.computed_steps

    def arrivals(self, first: int, count: int) -> np.ndarray:
        """As LinkModel.arrivals; past the recording, nothing arrives."""
        out = np.full(count, -1, dtype=np.int64)
        recorded = np.asarray(self.arrival_steps[first : first + count], dtype=np.int64)
        out[: recorded.size] = recorded
        return out


class ImpairedLink:
    """A LinkModel (or RecordedLink) applied to one flight's commands, step by step; reset()
    starts it afresh."""

    def __init__(self, model: LinkModel | RecordedLink) -> None:
        self.model = model
        self.reset()

    def reset(self) -> None:
        """Forget every command: the next step() is the first of a new flight."""
        self._applied: ActuatorOutput | None = None
        self._applied_index = -1
        self._pending: list[tuple[int, int, ActuatorOutput]] = []  # (arrival, index, output)
        self._arrivals = np.empty(0, dtype=np.int64)
        self._arrivals_first = 0

    def step(self, step: int, output: ActuatorOutput | None) -> ActuatorOutput:
        """What acts at `step`, given `output` computed at `step` from that step's state (None:
        the controller skipped this state, see `computes`; nothing from it ever arrives).

        A command applied for the first time keeps its diagnostics; a held one reports no MPC
        solve (as the real-time link's hold does). controller_ms is always this step's compute
        time: the controller ran this step whatever the link did with its command.
        """
        arrival = self._arrival(step) if output is not None else -1
        compute_ms = output.controller_ms if output is not None else 0.0
        if arrival == step:  # no newer command can have arrived: this one acts now
            self._pending.clear()
            return self._apply(step, output)
        if arrival > step:
            self._pending.append((arrival, step, output))
        newest = None
        if self._pending:
            arrived = [p for p in self._pending if p[0] <= step]
            if arrived:
                newest = max(arrived, key=lambda p: p[1])
                self._pending = [p for p in self._pending if p[0] > step and p[1] > newest[1]]
        if newest is not None and newest[1] > self._applied_index:
            applied = self._apply(newest[1], newest[2])
            return ActuatorOutput(applied.rotor_thrusts_n, applied.command, compute_ms)
        held = self._applied.command
        return ActuatorOutput(
            self._applied.rotor_thrusts_n,
            Command(held.thrust_torque, alpha=held.alpha, gains=held.gains),
            compute_ms,
        )

    def _apply(self, index: int, output: ActuatorOutput) -> ActuatorOutput:
        self._applied, self._applied_index = output, index
        return output

    def _arrival(self, step: int) -> int:
        if self._applied is None:  # the first command of the flight: the startup hold
            return step
        position = step - self._arrivals_first
        if not 0 <= position < len(self._arrivals):
            self._arrivals_first = step - step % BLOCK_STEPS
            self._arrivals = self.model.arrivals(self._arrivals_first, BLOCK_STEPS)
            position = step - self._arrivals_first
        return int(self._arrivals[position])


def round_trip_delay_ms(delay_steps: int, control_period_s: float) -> float:
    """The UDP round trip [ms] that gives `delay_steps` in real time: delay_steps periods.

    Real time applies the answer to state k at the first step whose deadline (tick + half a
    period) it beats, so a round trip of d periods (plus a compute time under half a period)
    acts at step k + d; the relay delays each direction by half of it.
    """
    if not (math.isfinite(control_period_s) and control_period_s > 0.0):
        raise InputError(f"control_period_s must be > 0, got {control_period_s!r}")
    return delay_steps * control_period_s * 1000.0
