"""Clocks a runtime steps its components on: the wall clock, or the simulator's clock from the bus.

Components never read a clock; runtimes pass ``now`` in.  ``wait_until`` lets a loop tick
at a fixed rate in whichever time the fleet runs on.
"""
from __future__ import annotations

import threading
import time
from typing import Callable, Protocol


class Clock(Protocol):
    def now(self) -> float: ...

    def wait_until(self, t: float, stop: threading.Event) -> bool:
        """Block until ``now() >= t``; False if ``stop`` was set first."""
        ...


class WallClock:
    """UTC epoch seconds (boards are expected to run NTP)."""

    def now(self) -> float:
        return time.time()

    def wait_until(self, t: float, stop: threading.Event) -> bool:
        while not stop.is_set():
            remaining = t - time.time()
            if remaining <= 0:
                return True
            stop.wait(min(remaining, 0.05))
        return False


class ClockQueue(Protocol):
    """Clock messages waiting to be read: ``drain() -> [(key, SimClock)]`` (a bus `Inbox`)."""

    def drain(self) -> list: ...


class BusClock:
    """The simulator's clock as heard on the bus (`agents.wire.SimClock`), extrapolated in between.

    The simulator publishes its clock every ``period_s`` of simulated time; between two
    messages the clock runs on at the speed factor for at most one period, so every
    process stays within one period of the simulator, and a stalled simulator stalls the
    clock.  The clock never runs backwards within one simulator run; a clock of a new run (a
    restarted simulator: another ``epoch``) starts it again from its time, counted in
    ``resets``, and ``on_reset`` callbacks are told the new time.
    """

    def __init__(self) -> None:
        self._t: float | None = None
        self._wall_at = 0.0
        self._speed = 1.0
        self._period = 0.04
        self._last = 0.0
        self._epoch: int | None = None
        self.resets = 0
        self.on_reset: list[Callable[[float], None]] = []
        self._cond = threading.Condition()
        self._queue: ClockQueue | None = None

    def follow(self, queue: ClockQueue) -> None:
        """Take the clock's messages from ``queue`` (a bus `Inbox` of `SimClock`), drained by the
        loop that waits on this clock, instead of ``update`` from a callback per message.

        The waiting loop is then the only thread that wakes for the clock, once a tick when the
        loop runs at the clock's rate (it sleeps until the next message is due): an agent's
        process saves the callback thread's wake-up and its hand-over (issue 19).  Other
        threads' ``now`` moves on as the loop drains (and extrapolates at most a period).
        """
        self._queue = queue

    def _poll(self) -> None:
        if self._queue is not None:
            for _key, m in self._queue.drain():
                self.update(m.stamp_s, m.speed_factor, m.period_s, m.epoch)

    @property
    def last_stamp(self) -> float | None:
        """The newest message's time (s), or None before the first."""
        return self._t

    def update(self, stamp_s: float, speed_factor: float = 1.0, period_s: float = 0.04, epoch: int = 0) -> None:
        reset = False
        with self._cond:
            if self._epoch is not None and epoch != self._epoch:
                self._t = self._last = stamp_s
                reset = True
                self.resets += 1
            if self._t is None or stamp_s > self._t or reset:
                self._t = stamp_s
                self._wall_at = time.monotonic()
                self._speed = speed_factor
                self._period = period_s
                self._cond.notify_all()
            self._epoch = epoch
        if reset:
            for callback in self.on_reset:
                callback(stamp_s)

    @property
    def started(self) -> bool:
        if self._t is None:
            self._poll()
        return self._t is not None

    def now(self) -> float:
        with self._cond:
            return self._now_locked()

    def _now_locked(self) -> float:
        if self._t is None:
            return 0.0
        extra = min((time.monotonic() - self._wall_at) * self._speed, self._period)
        self._last = max(self._last, self._t + extra)
        return self._last

    def wait_until(self, t: float, stop: threading.Event) -> bool:
        if self._queue is not None:
            return self._wait_polled(t, stop)
        with self._cond:
            resets = self.resets
            while not stop.is_set():
                now = self._now_locked()
                if (self._t is not None and now >= t) or self.resets != resets:
                    return True
                if self._t is None or t > self._t + self._period:
                    # beyond what the clock extrapolates: only the next message moves it there
                    wall = 0.05
                else:
                    wall = max((t - now) / self._speed, 0.0005)
                self._cond.wait(min(wall, 0.05))
        return False

    def _wait_polled(self, t: float, stop: threading.Event) -> bool:
        """`wait_until` on a followed queue: one sleep to the time, or to the message it needs."""
        resets = self.resets
        while not stop.is_set():
            self._poll()
            with self._cond:
                now = self._now_locked()
                if (self._t is not None and now >= t) or self.resets != resets:
                    return True
                if self._t is not None and t >= self._t + self._period:
                    # the time comes with the next message: sleep until it is due (a late one: again)
                    due = self._wall_at + self._period / self._speed - time.monotonic()
                    # late: polled again soon, then less often (a stalled simulator is not spun on)
                    wall = due + LATE_POLL_S if due > 0 else max(LATE_POLL_S, min(-due, 0.1) / 2)
                elif self._t is not None:
                    wall = max((t - now) / self._speed, 0.0005)
                else:
                    wall = LATE_POLL_S
            time.sleep(min(wall, 0.05))     # a plain sleep: `stop` is seen within 50 ms
        return False


LATE_POLL_S = 0.002     # a followed clock's wait past a message's due time, and its least between polls for a late one (s)


def run_periodic(clock: Clock, hz: float, stop: threading.Event, tick: Callable[[], None],
                 on_error: Callable[[BaseException], None], on_wait: Callable[[], None] | None = None) -> None:
    """Call ``tick`` every ``1/hz`` seconds of ``clock`` until ``stop`` is set.

    A bus clock that has not started yet is waited for (calling ``on_wait`` meanwhile: the loop
    is alive, not hung); a loop that falls more than five periods behind (overload, a clock
    jump) resynchronises instead of bursting.
    """
    period = 1.0 / hz
    next_t: float | None = None
    while not stop.is_set():
        if next_t is None:
            if isinstance(clock, BusClock) and not clock.started:
                if on_wait is not None:
                    on_wait()
                stop.wait(0.02)
                continue
            next_t = clock.last_stamp if isinstance(clock, BusClock) else clock.now()
        if not clock.wait_until(next_t, stop):
            break
        try:
            tick()
        except Exception as exc:  # a bad tick must not end the loop
            on_error(exc)
        next_t += period
        if next_t > clock.now() + 5 * period:        # the clock went back (a restarted simulator)
            next_t = clock.now()
        if clock.now() > next_t + 5 * period:
            next_t = clock.now()
