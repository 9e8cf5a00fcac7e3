"""`Safety`: what keeps the robots safe when the station is wrong, slow or gone.

* Every slot command carries a deadline ``safety.command_ttl_s`` after it was sent, the
  session's epoch (chosen by the runtime at start) and a sequence number that only grows
  within it: an agent drops stale, replayed or other sessions' commands and stops its robot
  when the last one expires.
* The station heartbeat goes out at ``safety.heartbeat_hz``: an agent that stops hearing it
  stops its robot.
* The group e-stop is a latch: sent at once when it changes and again every second, so an
  agent that joins late or missed it still learns it.  Each change is recorded.
* The group command also carries when the operator last released the group (a start or a
  resume): an agent that lost the station for longer than its latch time waits for a release
  made after that, so the group never moves again by itself after the station was lost.
"""
from __future__ import annotations

import math

from agents.wire.messages import AutomatonInput, GroupCommand, Pose2D, SlotCommand, StationHeartbeat
from fleetd.config import SafetyConfig
from fleetd.station.events import EStop, EventLog
from fleetd.station.group import Slot

GROUP_REPEAT_S = 1.0


class Safety:
    def __init__(self, cfg: SafetyConfig, station_id: str, events: EventLog, epoch: int = 0) -> None:
        self.cfg, self.station_id = cfg, station_id
        self.epoch = epoch
        self._events = events
        self.estop = False
        self.estop_reason = ""
        self.released_at_s = 0.0
        self._seq = 0
        self._group_seq = 0
        self._group_due = True
        self._last_group_t = -math.inf
        self._last_heartbeat_t = -math.inf
        self._heartbeat_seq = 0

    def set_estop(self, on: bool, now: float, reason: str) -> None:
        if on != self.estop:
            self.estop, self.estop_reason = on, reason if on else ""
            self._group_seq += 1
            self._group_due = True
            self._events.record(EStop(on, reason), now)

    def release(self, now: float) -> None:
        """The operator set the group going (a start or a resume): agents held after a lost
        station may move again.  Sent at once."""
        self.released_at_s = now
        self._group_due = True

    def on_clock_reset(self) -> None:
        """The clock went back (a restarted simulator): beat and repeat the latch at once; the last
        release was in the old time, so none stands."""
        self._last_heartbeat_t = self._last_group_t = -math.inf
        self._group_due = True
        self.released_at_s = 0.0

    def slot_commands(self, now: float, slots: dict[str, Slot], mode: AutomatonInput) -> list[SlotCommand]:
        """One command per robot in ``slots`` (in their order), each expiring ``command_ttl_s`` from now."""
        out = []
        for rid, slot in slots.items():
            self._seq += 1
            out.append(SlotCommand(
                stamp_s=now, deadline_s=now + self.cfg.command_ttl_s, seq=self._seq, epoch=self.epoch, robot_id=rid, mode=mode,
                target=Pose2D(x_m=slot.pose.x, y_m=slot.pose.y, yaw_rad=slot.pose.yaw),
                v_ref_mps=slot.v_ref, omega_ref_radps=slot.omega_ref, speed_limit_mps=slot.speed_limit))
        return out

    def heartbeat(self, now: float, coordinator_state: str) -> StationHeartbeat | None:
        """The heartbeat, when one is due."""
        # a quarter of a period early is on time: a loop ticking at the heartbeat's rate, with
        # jitter, must not skip every other beat
        if now - self._last_heartbeat_t < 0.75 / self.cfg.heartbeat_hz:
            return None
        self._last_heartbeat_t = now
        self._heartbeat_seq += 1
        return StationHeartbeat(stamp_s=now, station_id=self.station_id, coordinator_state=coordinator_state,
                                seq=self._heartbeat_seq, epoch=self.epoch)

    def group_command(self, now: float) -> GroupCommand | None:
        """The e-stop latch, when it changed or a repeat is due."""
        if not self._group_due and now - self._last_group_t < GROUP_REPEAT_S:
            return None
        self._group_due = False
        self._last_group_t = now
        return GroupCommand(stamp_s=now, seq=self._group_seq, epoch=self.epoch, estop=self.estop,
                            reason=self.estop_reason if self.estop else "", released_at_s=self.released_at_s)
