import pytest

from agents.config.loading import ConfigError, parse_config
from sim_backends.config.scenario import Scenario, load_scenario, shipped_scenarios
from tests.unit.sim_backends.test_world import BASE


def test_shipped_scenarios_load():
    paths = shipped_scenarios()
    assert paths, "no scenarios shipped"
    for p in paths:
        sc = load_scenario(p)
        assert sc.leader.lidar is not None, f"{p.name}: the leader should carry the lidar"


def test_load_by_name():
    assert load_scenario("default").scenario.name == "default"


@pytest.mark.parametrize("change,needle", [
    ({"robots": [{"id": "a", "pose": [0, 0, 0]}]}, "exactly one robot must have role 'leader'"),
    ({"robots": [{"id": "a", "role": "leader", "pose": [0, 0, 0]}, {"id": "a", "pose": [1, 0, 0]}]}, "unique"),
    ({"world": {"bounds_m": [0, 0, -1, 5]}}, "bounds_m"),
    ({"world": {"bounds_m": [0, 0, 5, 5], "obstacles": [{"name": "x", "polygon_m": [[0, 0], [1, 1], [2, 2]]}]}}, "zero area"),
    ({"robots": [{"id": "a", "role": "pilot", "pose": [0, 0, 0]}]}, "robots.0.role"),
    ({"mission": {"goals_m": []}}, "mission.goals_m"),
    ({"extra_table": {}}, "extra_table"),
])
def test_bad_scenarios_name_the_problem(change, needle):
    with pytest.raises(ConfigError, match=needle.replace("(", r"\(").replace(".", r"\.")):
        parse_config({**BASE, **change}, Scenario, source="bad.toml")


def test_prior_map_holds_what_the_prior_says():
    sc = parse_config(BASE, Scenario)
    assert sc.world.prior == "bounds" and sc.prior_map().obstacles == ()          # the default: the area only
    full = sc.prior_map("full")
    assert [o.name for o in full.obstacles] == ["wall"]                          # present at t = 0 only
    assert (full.x_min, full.y_min, full.x_max, full.y_max) == tuple(sc.world.bounds_m)
    none = sc.prior_map("none")
    assert none.obstacles == ()
    pts = [r.pose[:2] for r in sc.robots] + [tuple(g) for g in sc.mission.goals_m]
    assert none.x_min == min(p[0] for p in pts) - 20.0 and none.y_max == max(p[1] for p in pts) + 20.0
    with pytest.raises(ConfigError, match="world.prior"):
        parse_config({**BASE, "world": {**BASE["world"], "prior": "some"}}, Scenario, source="bad.toml")
