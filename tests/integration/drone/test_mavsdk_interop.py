"""Interoperability: MAVSDK (an independent ground-station implementation) flies the simulated
drone over real UDP — the check that the simulator speaks MAVLink like a real vehicle.

As with a real ArduPilot vehicle, MAVSDK gets no telemetry until it asks with ``set_rate_*``,
and no position (zeros) until the vehicle's EKF has an origin."""
import asyncio
import math

import pytest

from fleetd.config import OriginConfig
from sim_backends.runtime.drone_runner import SimDrone
from sim_backends.config.scenario import DroneSpec
from tests.conftest import free_port

mavsdk_asyncio = pytest.importorskip("mavsdk.asyncio", reason="the mavsdk package (dev extra) is not installed")


async def _first(gen, predicate, timeout_s: float):
    async def run():
        async for item in gen:
            if predicate(item):
                return item
    return await asyncio.wait_for(run(), timeout_s)


async def _fly(port: int, frame) -> dict:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    seen = {}
    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=15)
        telemetry, action = TelemetryAsync(system), ActionAsync(system)
        try:
            await _first(telemetry.subscribe_position(), lambda p: True, 2.0)
            seen["position_unasked"] = True
        except asyncio.TimeoutError:
            seen["position_unasked"] = False
        # ArduPilot sends nothing unasked: these are MAVSDK's SET_MESSAGE_INTERVAL requests.
        await telemetry.set_rate_position(10.0)     # GLOBAL_POSITION_INT
        await telemetry.set_rate_in_air(2.0)        # EXTENDED_SYS_STATE
        await telemetry.set_rate_battery(1.0)
        valid = lambda p: not math.isnan(p.latitude_deg) and p.latitude_deg != 0.0   # noqa: E731 (zeros: no EKF origin)
        pos = await _first(telemetry.subscribe_position(), valid, 30)
        seen["start"] = (pos.latitude_deg, pos.longitude_deg, pos.relative_altitude_m)
        seen["in_air_before"] = await _first(telemetry.subscribe_in_air(), lambda a: True, 10)
        await action.set_takeoff_altitude(8.0)
        await action.arm()
        await action.takeoff()
        await _first(telemetry.subscribe_position(), lambda p: p.relative_altitude_m > 7.0, 60)
        seen["in_air"] = await _first(telemetry.subscribe_in_air(), lambda a: a, 10)
        lat, lon, _ = frame.to_geodetic(10.0, 10.0, 0.0)
        await action.goto_location(lat, lon, pos.absolute_altitude_m + 8.0, 0.0)
        arrived = await _first(telemetry.subscribe_position(),
                               lambda p: math.dist(frame.to_local(p.latitude_deg, p.longitude_deg, 0)[:2], (10, 10)) < 1.0,
                               60)
        seen["arrived"] = frame.to_local(arrived.latitude_deg, arrived.longitude_deg, 0)[:2]
        await action.land()
        await _first(telemetry.subscribe_in_air(), lambda a: not a, 90)
        seen["armed_after"] = await _first(telemetry.subscribe_armed(), lambda a: not a, 30)
    return seen


def test_mavsdk_arms_takes_off_goes_to_a_point_and_lands():
    port = free_port()
    drone = SimDrone(DroneSpec(), OriginConfig(), f"udpout:127.0.0.1:{port}", speed_factor=4.0)
    drone.start()
    try:
        seen = asyncio.run(_fly(port, drone.frame))
    finally:
        drone.close()
    lat, lon, rel = seen["start"]
    x, y, _ = drone.frame.to_local(lat, lon, 0)
    assert seen["position_unasked"] is False          # nothing until set_rate_position, as with ArduPilot
    assert math.dist((x, y), DroneSpec().home_m) < 0.5 and abs(rel) < 0.2
    assert seen["in_air_before"] is False and seen["in_air"] is True
    assert math.dist(seen["arrived"], (10, 10)) < 1.0
    assert seen["armed_after"] is False
    assert drone.autopilot.state.on_ground
