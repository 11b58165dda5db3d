"""The two endpoints the wire tests pass messages between, as real MAVLink 2 bytes."""

import pytest

from quadcosim.link.wire import codec
from quadcosim.link.wire.endpoint import MavlinkEndpoint


@pytest.fixture()
def sim():
    return MavlinkEndpoint(codec.SIMULATOR, codec.CONTROLLER.system_id)


@pytest.fixture()
def ctl():
    return MavlinkEndpoint(codec.CONTROLLER, codec.SIMULATOR.system_id)
