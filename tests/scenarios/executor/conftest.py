"""Fixtures the executor tests share: the worker kit, a module's planned flights (from its
CAMPAIGN text, a campaign's) and those flights' rows flown one after another in this process."""

import pytest

from quadcosim.scenarios.campaign.plan import plan_flights
from quadcosim.scenarios.campaign.rows import finish_row
from quadcosim.scenarios.campaign.sampling import draw_samples
from quadcosim.scenarios.campaign.spec import campaign_from_toml
from quadcosim.scenarios.executor.flight_worker import FlightWorker
from quadcosim.scenarios.executor.worker_kit import WorkerKit


@pytest.fixture(scope="session")
def kit() -> WorkerKit:
    return WorkerKit.build()


@pytest.fixture(scope="module")
def flights(request) -> list:
    """The flights of the test module's CAMPAIGN (campaign TOML text)."""
    spec = campaign_from_toml(request.module.CAMPAIGN, f"{request.module.__name__}.toml")
    return plan_flights(spec, draw_samples(spec))


@pytest.fixture(scope="module")
def serial_rows(kit, flights) -> dict:
    """key -> row of every flight, flown by one FlightWorker in this process."""
    worker = FlightWorker.from_kit(kit)
    try:
        return {flight.key: worker.fly_for(flight, finish_row)[0] for flight in flights}
    finally:
        worker.close()
