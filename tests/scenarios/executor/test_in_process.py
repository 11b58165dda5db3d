"""Flights in this process: in order, an interrupt in a flight or between two is a stop that keeps
what was flown."""

import pytest

from quadcosim.registry import PYTHON_STEP
from quadcosim.scenarios.executor.flight_spec import FlightSpec
from quadcosim.scenarios.executor.in_process import InProcess
from quadcosim.scenarios.executor.landed import FlightsInterrupted, keep_result
from quadcosim.scenarios.experiments.run import prepare_scenario
from quadcosim.scenarios.flight.flight_record import COMPLETED, INTERRUPTED

STEPS = 20


def hover_specs(count: int) -> list[FlightSpec]:
    scenario = prepare_scenario("hover", duration_s=STEPS * 0.01).with_step(PYTHON_STEP)
    # the Python step: its progress comes every step (the compiled one's every chunk)
    return [FlightSpec(f"hover/{i}", scenario, "pid") for i in range(count)]


def test_the_flights_land_in_order() -> None:
    specs = hover_specs(3)
    landed = []
    InProcess().run(specs, keep_result, landed.append)
    assert [flight.index for flight in landed] == [0, 1, 2]
    assert [flight.spec for flight in landed] == specs
    assert all(f.value.status == COMPLETED and f.value.steps == STEPS for f in landed)


def test_an_interrupt_in_a_flight_hands_back_the_steps_it_flew() -> None:
    specs = hover_specs(3)

    def progress(spec: FlightSpec):
        def interrupting(step: int, steps: int) -> None:
            if spec is specs[1] and step == 10:
                raise KeyboardInterrupt("stop here")

        return interrupting

    landed = []
    with pytest.raises(FlightsInterrupted) as stopped:
        InProcess(progress=progress).run(specs, keep_result, landed.append)
    assert [flight.index for flight in landed] == [0]
    (partial,) = stopped.value.landed
    assert (partial.index, partial.interrupted) == (1, True)
    assert (partial.value.status, partial.value.steps) == (INTERRUPTED, 10)
    assert partial.value.message.endswith("stop here")
    assert stopped.value.reason == f"flight interrupted {partial.value.message}"


def test_an_interrupt_between_two_flights_flies_no_more() -> None:
    landed = []

    def on_landed(flight) -> None:
        landed.append(flight)
        raise KeyboardInterrupt("while writing")

    with pytest.raises(FlightsInterrupted, match="while writing") as stopped:
        InProcess().run(hover_specs(3), keep_result, on_landed)
    assert len(landed) == 1 and stopped.value.landed == []
