"""The dashboard in a real Chromium (Debian's, driven by Playwright) against the real processes:
the simulator with its drone, four agents and fleetd serving the page and the API.

The default scenario with ``prior = "full"``, so that the station knows the rocks from the start
(a goal clicked inside one is refused at once).  Every action is a real click or key on the page;
what the robots did is checked in the simulator's ground truth.  The map after the mission is
saved as ``test-output/dashboard-after-mission.png``."""
from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import pytest

from fleetd.security.api_users import UserStore
from sim_backends.runtime.launch import Stack
from tests.conftest import free_port, free_port_range, wait_for
from tests.e2e.conftest import E2E_SPEED, MISSION_TIMEOUT_S, Observer, mission_wait_s

pytestmark = [pytest.mark.e2e]

CHROMIUM = Path("/usr/bin/chromium")
# as root, on a closed network: no sandbox, nothing that calls home (docs/dashboard.md)
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--disable-quic", "--no-first-run"]
ROOT = Path(__file__).resolve().parents[2]
OUTPUT = ROOT / "test-output"
SCENARIO = ROOT / "sim_backends" / "scenarios" / "default.toml"


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is not installed (apt-get install chromium; .ci/run does)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def stack(tmp_path):
    scenario = tmp_path / "default_full.toml"
    scenario.write_text(SCENARIO.read_text().replace('prior = "bounds"', 'prior = "full"'))
    base = free_port_range(9)
    s = Stack(scenario, tmp_path / "run", base_port=base, api_port=free_port(), speed_factor=E2E_SPEED,
              fleet=f"web{base}", with_drone=True)
    s.start()
    s.wait_online(timeout_s=60)
    yield s
    s.stop()


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport={"width": 1400, "height": 850})
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    yield pg
    context.close()
    assert not errors, errors


def sign_in(page, stack: Stack, token: str) -> None:
    page.goto(f"http://127.0.0.1:{stack.api_port}/")
    page.fill("#signin input", token)
    page.click("#signin button")
    page.wait_for_selector("#link.link-live", timeout=30_000)


def click_world(page, x: float, y: float) -> None:
    """A real click on the map where the world point (x, y) (metres) is drawn."""
    px, py = page.evaluate("([x, y]) => { const p = fleetd.map.latLngToContainerPoint([y, x]); return [p.x, p.y]; }",
                           [x, y])
    box = page.locator("#map").bounding_box()
    page.mouse.click(box["x"] + px, box["y"] + py)


def drag_goal(page, k: int, x: float, y: float) -> None:
    """Drag the k-th goal marker on the map to the world point (x, y) with the mouse."""
    box = page.locator(".goal").nth(k).bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    px, py = page.evaluate("([x, y]) => { const p = fleetd.map.latLngToContainerPoint([y, x]); return [p.x, p.y]; }",
                           [x, y])
    m = page.locator("#map").bounding_box()
    page.mouse.move(m["x"] + px, m["y"] + py, steps=8)
    page.mouse.up()


def mission_text(page) -> str:
    return page.inner_text("#mission")


def speeds(observer: Observer) -> list[float]:
    truth = observer.latest_truth()
    return [abs(r.v_mps) for r in truth.robots] if truth else []


@pytest.mark.timeout(MISSION_TIMEOUT_S)
def test_an_operator_runs_the_mission_from_the_dashboard(stack, page):
    observer = Observer(stack)
    try:
        sign_in(page, stack, stack.token)
        # four robots and the drone on the map (their labels), the four in the list
        page.wait_for_function("document.querySelectorAll('.robot-label').length === 4", timeout=30_000)
        page.wait_for_selector(".drone-label", timeout=30_000)
        assert page.locator("#robot-list li").count() == 4
        assert page.inner_text("#user") == "operator (operator)"
        # the drone up from the page: it escorts the group while the mission runs
        wait_for(lambda: "link connected" in page.inner_text("#drone-status"), 30, "the drone's link in the page")
        page.click("#drone-controls button:has-text('Escort')")

        # a goal in a rock the station knows: refused, the reason beside the point
        click_world(page, 14.0, 11.0)
        refused = page.wait_for_selector(".goal-refused", timeout=10_000)
        assert "rock_north" in refused.inner_text(), refused.inner_text()
        assert page.locator(".goal-item").count() == 0

        # the formation: a column, and the page shows it
        page.select_option("#formation", "column")
        wait_for(lambda: "column" in mission_text(page), 10, "the page to show the column")
        page.select_option("#formation", "wedge")
        wait_for(lambda: "wedge" in mission_text(page), 10, "the page to show the wedge")

        # two goals clicked, listed; start
        click_world(page, 20.0, 2.0)
        page.wait_for_function("document.querySelectorAll('.goal-item').length === 1", timeout=10_000)
        click_world(page, 34.0, 8.0)
        page.wait_for_function("document.querySelectorAll('.goal-item').length === 2", timeout=10_000)
        # a third goal, moved up the list, then deleted; B dragged 2 m south and back
        click_world(page, 28.0, -4.0)
        page.wait_for_function("document.querySelectorAll('.goal-item').length === 3", timeout=10_000)
        page.click("[data-goal=C] button[title^=earlier]")
        wait_for(lambda: [round(g["x_m"]) for g in stack.request("GET", "/mission")[1]["goals"]] == [20, 28, 34], 10,
                 "the goal moved up the queue")
        page.click("[data-goal=B] button[title^=delete]")
        page.wait_for_function("document.querySelectorAll('.goal-item').length === 2", timeout=10_000)
        drag_goal(page, 1, 34.0, 6.0)
        wait_for(lambda: round(stack.request("GET", "/mission")[1]["goals"][1]["y_m"]) == 6, 10, "goal B dragged")
        wait_for(lambda: ", 6.0)" in page.inner_text("[data-goal=B]"), 10, "the page to show goal B moved")
        drag_goal(page, 1, 34.0, 8.0)
        wait_for(lambda: round(stack.request("GET", "/mission")[1]["goals"][1]["y_m"]) == 8, 10, "goal B back")
        goals = stack.request("GET", "/mission")[1]["goals"]
        assert [(round(g["x_m"]), round(g["y_m"])) for g in goals] == [(20, 2), (34, 8)]
        assert page.is_disabled("[data-action=resume]") and "paused" in page.get_attribute("[data-action=resume]", "title")
        page.click("[data-action=start]")
        wait_for(lambda: "keep formation" in mission_text(page), 60, "the group to move off")

        # pause: the robots stand (ground truth); resume: they go on
        wait_for(lambda: max(speeds(observer), default=0) > 0.2, 30, "the group to be moving")
        page.click("[data-action=pause]")
        wait_for(lambda: mission_text(page).startswith("stop"), 10, "the page to show the pause")
        wait_for(lambda: max(speeds(observer)) < 0.02, 10, "every robot to stand after the pause")
        page.click("[data-action=resume]")
        wait_for(lambda: max(speeds(observer)) > 0.2, 30, "the group to move again after the resume")

        limit = mission_wait_s(stack)
        wait_for(lambda: "mission complete" in mission_text(page), limit, "the page to report the mission's success")
        assert "2/2 goals" in mission_text(page)
        assert page.locator(".goal-item.goal-reached").count() == 2
        # the drone flew over the group; its camera's newest frame is in the panel
        drone = stack.request("GET", "/drone")[1]
        assert drone["alt_m"] > 5.0
        wait_for(lambda: len(stack.request("GET", "/drone")[1]["footprint_m"] or []) == 4, 30,
                 "the camera's footprint on the ground")
        page.click("#camera-panel summary")
        page.wait_for_function("document.getElementById('camera').naturalWidth > 0", timeout=30_000)
        assert page.inner_text("#camera-caption").startswith("frame ")
        OUTPUT.mkdir(exist_ok=True)
        page.screenshot(path=str(OUTPUT / "dashboard-after-mission.png"))

        # the e-stop key: a new goal, the group under way, Escape: every robot stands
        click_world(page, 26.0, -2.0)
        page.wait_for_function("document.querySelectorAll('.goal-item').length === 1", timeout=10_000)
        page.click("[data-action=start]")
        wait_for(lambda: max(speeds(observer), default=0) > 0.2, 60, "the group to be moving again")
        page.keyboard.press("Escape")
        wait_for(lambda: max(speeds(observer)) < 0.02, 10, "every robot to stand after the e-stop key")
        # the stop aborts the mission (back to initial) with the group e-stop latched on every robot
        wait_for(lambda: all(r["halt"] == "estop" for r in stack.request("GET", "/fleet")[1]["robots"]), 10,
                 "every robot to report the e-stop")
        assert stack.request("GET", "/mission")[1]["state"] == "initial"
        assert not observer.collisions

        # the drone: a survey of a rectangle drawn on the map, then home
        page.click("#drone-controls button:has-text('Survey')")
        m = page.locator("#map").bounding_box()
        corners = [page.evaluate("([x, y]) => { const p = fleetd.map.latLngToContainerPoint([y, x]); "
                                 "return [p.x, p.y]; }", xy) for xy in ([10.0, -8.0], [30.0, 8.0])]
        page.mouse.move(m["x"] + corners[0][0], m["y"] + corners[0][1])
        page.mouse.down()
        page.mouse.move(m["x"] + corners[1][0], m["y"] + corners[1][1], steps=10)
        page.mouse.up()
        wait_for(lambda: stack.request("GET", "/drone")[1]["behaviour"] == "survey", 20, "the drone to survey")
        assert "survey" in page.inner_text("#message")
        time.sleep(1.0)         # drawing the area is not a click for a goal (it had added one)
        assert len(stack.request("GET", "/mission")[1]["goals"]) == 1
        page.click("#drone-controls button:has-text('Return')")
        wait_for(lambda: stack.request("GET", "/drone")[1]["behaviour"] == "return", 20, "the drone to return")
        wait_for(lambda: "return" in page.inner_text("#drone-status"), 10, "the page to show the return")
    finally:
        observer.close()


def test_a_viewer_commands_nothing_and_the_page_outlives_a_fleetd_restart(stack, page):
    token = UserStore(stack.run_dir / "data").add("watcher", "viewer")
    sign_in(page, stack, token)
    assert page.inner_text("#user") == "watcher (viewer)"
    page.wait_for_function("document.querySelectorAll('#robot-list li').length === 4", timeout=30_000)
    for action in ("start", "pause", "resume", "stop"):
        assert page.is_disabled(f"[data-action={action}]")
        assert "viewer" in page.get_attribute(f"[data-action={action}]", "title")
    assert page.is_disabled("#estop") and page.is_disabled("#formation")
    click_world(page, 20.0, 2.0)                        # a viewer's click adds nothing
    time.sleep(1.0)
    assert stack.request("GET", "/mission")[1]["goals"] == []
    # sent anyway, with the page's own session: refused
    status = page.evaluate("fetch('/api/v1/mission/start', {method: 'POST', headers: {'Content-Type': "
                           "'application/json'}, body: '{}'}).then(r => r.status)")
    assert status == 403

    # a board that runs another build (its AgentInfo, sent with r4's own certificate) is marked
    from agents.transport.bus import Bus
    from agents.wire.agent_info import AgentInfo
    from agents.wire.keys import FleetKeys

    other = Bus(stack.bus_for("r4", listen=f"tcp/127.0.0.1:{free_port()}"))
    try:
        info = AgentInfo(stamp_s=0.0, robot_id="r4", version="0.0.9+another")
        deadline = time.monotonic() + 30
        while page.query_selector("#robot-list li[data-robot=r4] .version") is None:
            assert time.monotonic() < deadline, "no version warning for r4"
            other.publish(FleetKeys(stack.fleet).robot_info("r4"), info)
            time.sleep(0.3)
        text = page.inner_text("#robot-list li[data-robot=r4] .version")
        assert "0.0.9+another" in text and stack.request("GET", "/fleet")[1]["station_version"] in text
    finally:
        other.close()

    page.evaluate("window.loadedOnce = true")
    stack.kill("fleetd", signal.SIGKILL)
    killed = time.monotonic()
    page.wait_for_selector("#link.link-disconnected", timeout=5_000)
    assert time.monotonic() - killed < 2.0 + 0.5, "the page said disconnected too late"
    assert "stale" in page.get_attribute("body", "class")
    stack.start(["fleetd"])
    page.wait_for_selector("#link.link-live", timeout=60_000)
    assert page.evaluate("window.loadedOnce === true"), "the page reloaded"
    assert page.inner_text("#user") == "watcher (viewer)"        # the session outlived the restart
    assert json.loads(page.evaluate("JSON.stringify(fleetd.store.state.fleet.robots.length)")) == 4
