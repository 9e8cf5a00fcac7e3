"""The deployment shape: a router (the station) and clients (the boards), on loopback."""
from agents.config.bus import BusConfig
from agents.transport.bus import Bus
from agents.wire.keys import FleetKeys
from agents.wire.messages import StationHeartbeat
from tests.conftest import free_port, wait_for

KEYS = FleetKeys("site")


def test_clients_reach_each_other_through_the_router():
    ep = f"tcp/127.0.0.1:{free_port()}"
    router = Bus(BusConfig(mode="router", fleet="site", listen=(ep,)))
    station = Bus(BusConfig(mode="client", fleet="site", connect=(ep,)))
    board = Bus(BusConfig(mode="client", fleet="site", connect=(ep,)))
    try:
        heard, presence = [], []
        board.subscribe(KEYS.station_heartbeat, StationHeartbeat, lambda _k, m: heard.append(m.seq))
        station.watch_presence(KEYS.alive_all, lambda k, alive: presence.append((k, alive)))
        board.declare_presence(KEYS.alive_agent("r1"))

        def beat():
            station.publish(KEYS.station_heartbeat,
                            StationHeartbeat(stamp_s=0.0, station_id="st", coordinator_state="initial", seq=len(heard)))
            return heard
        wait_for(beat, 15, "a heartbeat from one client to the other through the router", poll_s=0.05)
        wait_for(lambda: (KEYS.alive_agent("r1"), True) in presence, 15, "the board's presence through the router")
    finally:
        board.close()
        station.close()
        router.close()
