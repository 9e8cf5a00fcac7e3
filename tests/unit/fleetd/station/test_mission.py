from fleetd.station.events import EventLog, GoalReached, GoalsAdded
from fleetd.station.mission import Mission


def test_mission_queue_and_what_it_records():
    log = EventLog()
    m = Mission(log)
    assert m.set_goals([(1, 1), (2, 2)], 0.0) == ()
    assert m.current == (1, 1) and m.remaining == 2 and not m.on_last_goal
    m.advance(3.0)
    assert m.current == (2, 2) and m.on_last_goal
    assert m.set_goals([(3, 3)], 3.5, append=True) == ()
    assert not m.on_last_goal and m.remaining == 2
    m.advance(4.0)
    m.advance(5.0)
    assert m.current is None and m.reached == [3.0, 4.0, 5.0]
    added = [e.event for e in log.of(GoalsAdded)]
    assert added == [GoalsAdded(((1, 1), (2, 2)), False, ()), GoalsAdded(((3, 3),), True, ())]
    assert [(e.stamp_s, e.event.index, e.event.remaining) for e in log.of(GoalReached)] == \
        [(3.0, 0, 1), (4.0, 1, 1), (5.0, 2, 0)]


def test_replacing_goals_says_which_unreached_goals_went():
    log = EventLog()
    m = Mission(log)
    m.set_goals([(1, 1), (2, 2), (3, 3)], 0.0)
    m.advance(1.0)
    assert m.set_goals([(9, 9)], 2.0) == ((2, 2), (3, 3))
    assert m.index == 0 and m.reached == [] and m.goals == [(9, 9)]
    assert log.of(GoalsAdded)[-1].event.replaced == ((2, 2), (3, 3))
    assert "queued, replacing 2 unreached" in log.of(GoalsAdded)[-1].event.summary()
    assert log.of(GoalsAdded)[0].event.summary().startswith("3 goal(s) queued: ")
