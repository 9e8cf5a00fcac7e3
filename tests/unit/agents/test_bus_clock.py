"""The simulator's clock as the other processes hear it: never back within a run, started again
by a restarted simulator (another epoch) instead of freezing everyone (issue 13 part 6)."""
import threading

from agents.runtime.clock import BusClock, run_periodic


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
