"""The simulator's clock as the other processes hear it: never back within a run, started again
by a restarted simulator (another epoch) instead of freezing everyone (issue 13 part 6)."""
import threading

from agents.runtime.clock import BusClock, run_periodic
from tests.conftest import wait_for


def test_an_old_stamp_is_ignored_but_a_new_run_starts_the_clock_again():
    clock = BusClock()
    heard = []
    clock.on_reset.append(heard.append)
    clock.update(100.0, epoch=1)
    clock.update(50.0, epoch=1)                 # a late message of the same run
    assert clock.now() >= 100.0 and clock.resets == 0
    clock.update(0.04, epoch=2)                 # the simulator restarted
    assert clock.now() < 1.0 and clock.resets == 1 and heard == [0.04]


def test_a_periodic_loop_goes_on_after_the_clock_went_back():
    clock = BusClock()
    clock.update(500.0, speed_factor=1.0, period_s=10.0, epoch=1)
    ticks, stop = [], threading.Event()
    thread = threading.Thread(target=run_periodic, args=(clock, 50.0, stop, lambda: ticks.append(clock.now()),
                                                         lambda exc: None), daemon=True)
    thread.start()
    try:
        deadline = threading.Event()
        deadline.wait(0.3)
        clock.update(0.0, speed_factor=1.0, period_s=10.0, epoch=2)
        n = len(ticks)
        for _ in range(100):                     # the loop ticks on the new time, not waiting for 500 s
            if len(ticks) > n + 5:
                break
            deadline.wait(0.05)
        assert len(ticks) > n + 5 and ticks[-1] < 100.0
    finally:
        stop.set()
        thread.join(2)


def _publish_clock(bus, key: str, stop: threading.Event, epoch: int, start_s: float = 0.0, period_s: float = 0.04) -> None:
    """The simulator's side: a `SimClock` each period of wall time (speed 1), as `sim_backends` sends it."""
    from agents.wire.messages import SimClock

    k = 0
    while not stop.is_set():
        bus.publish(key, SimClock(stamp_s=start_s + k * period_s, speed_factor=1.0, period_s=period_s, epoch=epoch),
                    reliable=False)
        k += 1
        stop.wait(period_s)


def test_a_loop_on_a_followed_clock_ticks_once_a_message_and_starts_again_on_a_new_run(bus_mesh):
    """The agent's clock is drained by its loop (no callback per message): the loop ticks at the
    simulator's rate on the messages' own times, and a restarted simulator starts it again."""
    from agents.wire.keys import FleetKeys
    from agents.wire.messages import SimClock

    sim, agent = bus_mesh(), bus_mesh()
    key = FleetKeys("test").sim_clock
    clock = BusClock()
    clock.follow(agent.inbox(key, SimClock, capacity=4))
    heard = []
    clock.on_reset.append(heard.append)
    ticks, stop, sim_stop = [], threading.Event(), threading.Event()
    loop = threading.Thread(target=run_periodic, args=(clock, 25.0, stop, lambda: ticks.append(clock.now()),
                                                       lambda exc: None), daemon=True)
    publisher = threading.Thread(target=_publish_clock, args=(sim, key, sim_stop, 1, 100.0), daemon=True)
    publisher.start()
    loop.start()
    try:
        wait_for(lambda: len(ticks) >= 20, timeout_s=30, what="20 ticks on the followed clock")
        first = list(ticks)
        # one tick a period of the simulator's time, none skipped or doubled (a late message is
        # caught up on when it comes), each at or after its time
        periods = round((first[-1] - first[0]) / 0.04)
        assert first[0] >= 100.0 and all(b >= a for a, b in zip(first, first[1:]))
        assert len(first) - 1 == periods, first
        sim_stop.set()
        publisher.join(2)
        frozen = len(ticks)
        threading.Event().wait(0.5)         # a stalled simulator stalls the loop (one extrapolated period at most)
        assert len(ticks) <= frozen + 2
        sim_stop.clear()
        publisher = threading.Thread(target=_publish_clock, args=(sim, key, sim_stop, 2, 0.0), daemon=True)
        publisher.start()
        wait_for(lambda: heard and len(ticks) > frozen + 10, timeout_s=30, what="ticks after the simulator's restart")
        assert clock.resets == 1 and heard[0] < 5.0 and ticks[-1] < 50.0
    finally:
        stop.set()
        sim_stop.set()
        loop.join(2)
        publisher.join(2)
