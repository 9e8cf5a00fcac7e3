from agents.logic.watchdog import LinkTimes, halt_reason
from agents.logic.watchdog import HaltReason as H

OK = LinkTimes(heartbeat_at=9.9, command_at=9.95, command_deadline=10.4, odometry_at=9.99)


def reason(now=10.0, link=OK, estop=False):
    return halt_reason(now, link, estop, timeout_s=0.5, sensor_timeout_s=0.5)


def test_all_fresh_means_no_halt():
    assert reason() is H.NONE


def test_estop_wins_over_everything():
    assert reason(estop=True) is H.ESTOP
    assert reason(link=LinkTimes(None, None, None, None), estop=True) is H.ESTOP


def test_station_lost_after_the_timeout():
    assert reason(now=10.39) is H.NONE
    assert reason(now=10.41) is H.STATION_LOST
    assert reason(link=LinkTimes(None, 9.95, 10.4, 9.99)) is H.STATION_LOST


def test_expired_or_missing_command():
    assert reason(link=LinkTimes(9.99, 9.5, 9.99, 9.99)) is H.NO_COMMAND     # deadline passed
    assert reason(link=LinkTimes(9.99, None, None, 9.99)) is H.NO_COMMAND


def test_stale_odometry_is_a_driver_fault():
    assert reason(link=LinkTimes(9.99, 9.99, 10.4, 9.0)) is H.DRIVER_FAULT
