"""Slots a follower can reach (`fleetd.formation.slot_clearance`), and the station moving a
follower's slot off a rock it knows."""
import math

import numpy as np

from fleetd.formation.slot_clearance import reachable_place


def grids():
    rock = np.zeros((40, 40), bool)             # 0.25 m cells from (0, 0): a 10 x 10 m square
    rock[12:18, 12:28] = True                   # y 3..4.5, x 3..7
    clear = np.zeros_like(rock)
    clear[10:20, 10:30] = True                  # within 0.5 m of it
    return clear, rock


def place(slot, follower, max_shift=3.0):
    clear, rock = grids()
    return reachable_place(slot, follower, clear, rock, 0.25, 0.0, 0.0, max_shift)


def test_a_clear_slot_in_sight_stays():
    assert place((1.0, 1.0), (0.5, 0.5)) == (1.0, 1.0)
    assert place((-3.0, 20.0), (0.5, 0.5)) == (-3.0, 20.0)          # outside the grid: as it is


def test_a_slot_in_the_margin_moves_out_on_the_followers_side():
    x, y = place((5.0, 2.8), (5.0, 0.5))                             # just inside the south margin
    assert abs(x - 5.0) <= 0.125 and math.isclose(y, 2.375)          # straight out of it, south
    x, y = place((5.0, 4.9), (5.0, 8.0))                             # north margin, follower north
    assert y > 5.0 and abs(x - 5.0) <= 0.3


def test_a_slot_hidden_behind_the_rock_comes_round_to_where_the_follower_sees():
    # the follower west of the rock, level with it; its slot beyond the rock's east end
    x, y = place((7.8, 3.8), (2.2, 3.8))
    clear, rock = grids()
    cell = (int(y / 0.25), int(x / 0.25))
    assert not clear[cell]
    from fleetd.planning.smoothing import in_sight
    assert in_sight(rock, (int(3.8 / 0.25), int(2.2 / 0.25)), cell)
    assert math.dist((x, y), (7.8, 3.8)) < math.dist((2.2, 3.8), (7.8, 3.8)) - 1.5    # on the way round


def test_a_way_point_is_near_the_follower_and_none_when_it_is_walled_in():
    x, y = place((5.0, 3.7), (5.0, 0.5), max_shift=0.5)              # a slot deep in the margin
    assert math.dist((x, y), (5.0, 0.5)) <= 0.5 + 0.18 and y > 0.5      # a step toward it, no further
    clear, rock = grids()
    walled = rock.copy()
    walled[0:6, 0:6] = True
    walled[1:5, 1:5] = False                                          # a box round the follower ...
    margin = clear.copy()
    margin[0:6, 0:6] = True                                           # ... too tight to leave its margin
    assert reachable_place((5.0, 0.6), (0.6, 0.6), margin, walled, 0.25, 0.0, 0.0, 0.5) is None
    x, y = reachable_place((5.0, 0.6), (0.6, 0.6), clear, walled, 0.25, 0.0, 0.0, 0.5)
    assert x > 0.6 and x < 1.25                                       # roomy: toward the slot, inside


def test_the_station_moves_a_followers_slot_off_a_rock_it_knows():
    from agents.wire.messages import RobotRole
    from agents.wire.messages import RobotAutomatonState as RA
    from fleetd.config import StationConfig
    from fleetd.mapping.polygon import Polygon
    from fleetd.station import Station
    from tests.unit.fleetd.test_station import state

    rock = [[-2.5, 0.8], [-0.8, 0.8], [-0.8, 2.5], [-2.5, 2.5]]      # where the wedge's one slot falls
    cfg = StationConfig.model_validate({"planner": "jump_point", "map": {
        "bounds_m": [-20, -20, 40, 20], "obstacles": [{"name": "rock", "polygon_m": rock}]},
        "mission": {"spacing_m": 2.0, "leader_speed_mps": 0.5, "slot_clearance_m": 0.6}})
    st = Station(cfg)
    for rid, role, xy in (("r1", RobotRole.LEADER, (0, 0)), ("r2", RobotRole.FOLLOWER, (-1.4, -1.4))):
        st.on_presence(rid, True, 0.0)
        st.on_robot_state(state(rid, *xy, role=role), 0.0)
    st.set_goals([(15, 0)])
    st.start(0.0)
    st.step(0.05)
    st.on_robot_state(state("r1", 0, 0, role=RobotRole.LEADER, automaton=RA.REFORMING, at_slot=True), 0.1)
    st.on_robot_state(state("r2", -1.4, -1.4, automaton=RA.REFORMING, at_slot=True), 0.1)
    st.step(0.1)
    out = st.step(0.15)
    t = next(c for c in out.commands if c.robot_id == "r2").target
    nominal = (-1.414, 1.414)                                          # in the rock
    assert math.dist((t.x_m, t.y_m), nominal) > 0.3
    assert Polygon(tuple(map(tuple, rock))).distance(t.x_m, t.y_m) >= 0.6 - 0.25   # clear, to a cell
    # off (the default), the slot is where the shape puts it
    st2 = Station(cfg.model_copy(update={"mission": cfg.mission.model_copy(update={"slot_clearance_m": 0.0})}))
    assert st2.route.reachable_slot(nominal, (-1.4, -1.4)) == nominal


def test_a_follower_in_front_of_a_thin_rock_is_led_round_it():
    """A thin rock, tall across the way (a log): the follower in front of the middle of its face
    sees no place beyond, and every place it sees on its side is farther from the slot, just
    beyond, than where it stands.  The way points, followed one after the other, take it round."""
    solid = np.zeros((40, 40), bool)           # 0.25 m cells from (0, 0)
    solid[7:25, 15:21] = True                  # the rock x 4..5, y 2..6, grown by 0.25 m
    clear = np.zeros_like(solid)
    clear[6:26, 14:22] = True                  # its 0.5 m margin
    slot, at = (5.9, 4.0), (3.4, 4.0)
    for _ in range(20):
        nxt = reachable_place(slot, at, clear, solid, 0.25, 0.0, 0.0, 3.0)
        assert nxt is not None
        if nxt == slot:
            break
        assert math.dist(nxt, at) <= 3.0 + 0.18 and not clear[int(nxt[1] / 0.25), int(nxt[0] / 0.25)]
        assert math.dist(nxt, at) > 0.2, "stuck"
        at = nxt
    assert nxt == slot


def test_the_way_round_a_rock_counts_cells_past_it():
    from fleetd.formation.slot_clearance import way_round

    _, rock = grids()
    d = way_round(rock, (15, 32), (15, 8), 6)          # slot east of the rock, a follower west of it
    assert d[15, 32] == 0 and math.isinf(d[15, 20])     # inside the rock: no way
    assert d[15, 8] > 24 + 2                            # farther than straight across (24 cells)
    assert d[15, 8] < 40 and math.isinf(d[39, 0])       # round one end; the far corner is outside the box
