// The dashboard's entry point: sign in, then the map, the controls and the panels, all fed by
// the stream.  Where each part lives: map/layers/* (what is drawn), controls/* (what the
// operator does, through the public API), panels/* (lists beside the map), api/* (REST and
// the stream), state/store.ts (the one place the fleet's data is held).

import * as L from "leaflet";
import { get } from "./api/client";
import { Stream } from "./api/stream";
import type { StationEvent, StreamFrame } from "./api/types";
import { askForToken, currentSession, signOut, tradeToken } from "./auth/signin";
import { mountDroneControls } from "./controls/drone";
import { mountEstop } from "./controls/estop";
import { mountFormation } from "./controls/formation";
import { GoalEditor } from "./controls/goals";
import { mountMissionControls } from "./controls/mission";
import { DroneLayer } from "./map/layers/drone";
import { GoalsLayer } from "./map/layers/goals";
import { KnownMapLayer } from "./map/layers/known_map";
import { MapImagesLayer } from "./map/layers/map_images";
import { RobotsLayer } from "./map/layers/robots";
import { RouteLayer } from "./map/layers/route";
import { TrailsLayer } from "./map/layers/trails";
import { createMap } from "./map/view";
import { mountCamera } from "./panels/camera";
import { mountEvents } from "./panels/events";
import { mountRobotList } from "./panels/robots";
import { Store } from "./state/store";

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;

function say(text: string, bad = false): void {
  const el = $("message");
  el.textContent = text;
  el.className = bad ? "bad" : "";
}

function missionSummary(f: StreamFrame): string {
  const m = f.mission;
  if (m.state === "initial" && m.goals.length && m.goals_reached >= m.goals.length) {
    return `mission complete: ${m.goals_reached}/${m.goals.length} goals reached`;
  }
  return `${m.state.replace("_", " ")} · goals ${m.goals_reached}/${m.goals.length} · ${m.formation}`;
}

async function start(store: Store): Promise<void> {
  const session = store.state.session!;
  $("user").textContent = session.auth ? `${session.user} (${session.role})` : "no sign-in (loopback)";
  $("signout").hidden = !session.auth;
  $("signout").onclick = () => void signOut();
  document.body.classList.toggle("viewer", session.role !== "operator");

  const view = createMap($("map"));
  const images = new MapImagesLayer();
  const known = new KnownMapLayer();
  const trails = new TrailsLayer(), route = new RouteLayer(), robots = new RobotsLayer(), droneLayer = new DroneLayer();
  const editor = new GoalEditor(store, (p, why) => goals.refused(p, why), say);
  const goals = new GoalsLayer((k, to) => void editor.move(k, to), () => store.canCommand);
  view.addLayer("drone mosaic", images.mosaic.overlay);
  view.addLayer("known obstacles", known.group);
  view.addLayer("occupancy (inflated)", images.occupancy.overlay, true);
  view.addLayer("lidar map", images.lidar.overlay);
  view.addLayer("drone map obstacles", images.obstacles);
  view.addLayer("trails", trails.group);
  view.addLayer("route", route.group);
  view.addLayer("slots", robots.slots);
  view.addLayer("goals", goals.group);
  view.addLayer("drone", droneLayer.group);
  view.addLayer("robots", robots.group);
  images.start((meta) => {
    $("map-state").textContent = !meta ? "no map" : !meta.available ? "map: none yet"
      : meta.growing ? `map v${meta.version}, growing` : `map v${meta.version}: ${meta.not_growing_because ?? "not growing"}`;
  });

  mountMissionControls($("mission-controls"), store, say);
  mountEstop($<HTMLButtonElement>("estop"), store, say);
  const drone = mountDroneControls($("drone-controls"), $("drone-status"), view.map, store, say);
  view.map.on("click", (e: L.LeafletMouseEvent) => {
    if (store.canCommand && store.state.link === "live" && !drone.drawing()) {
      void editor.add({ x_m: e.latlng.lng, y_m: e.latlng.lat });
    }
  });
  mountCamera($<HTMLImageElement>("camera"), $<HTMLDetailsElement>("camera-panel"), $("camera-caption"));
  void known.load().catch(() => undefined);
  mountFormation($<HTMLSelectElement>("formation"), store, say);
  editor.mountList($("goal-list"));
  mountRobotList($("robot-list"), store, (id) => {
    const at = robots.position(id);
    if (at) view.map.setView(at, Math.max(view.map.getZoom(), 4));
  }, say);
  mountEvents($("events"), store);

  // for a console or a test driving the page: the map (world <-> screen) and the state
  (window as unknown as { fleetd: object }).fleetd = { map: view.map, store };

  let framed = false;
  store.subscribe((s) => {
    document.body.classList.toggle("stale", s.link !== "live");
    $("link").textContent = s.link === "live" ? "live" : `${s.link.replace("_", " ")}${s.linkWhy ? `: ${s.linkWhy}` : ""}`;
    $("link").className = `link-${s.link}`;
    const f = s.fleet as StreamFrame | null;
    if (!f) return;
    $("clock").textContent = `t = ${f.clock_s.toFixed(1)} s`;
    $("mission").textContent = missionSummary(f);
    robots.draw(f.robots);
    trails.draw(f.robots);
    const leader = f.robots.find((r) => r.role === "leader")?.pose ?? null;
    route.draw(f.mission.route, leader);
    goals.draw(f.mission);
    droneLayer.draw(f.drone);
    if (!framed) {          // the first frame: the whole area the station plans in, outlined
      framed = true;
      const [x0, y0, x1, y1] = f.bounds_m;
      const area = L.latLngBounds(L.latLng(y0, x0), L.latLng(y1, x1));
      L.rectangle(area, { color: "#868e96", weight: 1, fill: false, dashArray: "8 4", interactive: false }).addTo(view.map);
      view.map.fitBounds(area, { padding: [10, 10] });
    }
  });

  const log = await get<{ events: StationEvent[]; last_seq: number }>("/events?after=0&limit=500").catch(() => null);
  const stream = new Stream((frame) => store.update({ fleet: frame }, frame.events), (link, why) => {
    store.update({ link, linkWhy: why });
    if (link === "signed_out") askForToken($<HTMLFormElement>("signin"), (s) => { store.update({ session: s }); stream.start(); });
  });
  if (log) { store.update({}, log.events); stream.resumeAfter(log.last_seq); }
  stream.start();
}

async function boot(): Promise<void> {
  const store = new Store();
  // `make demo` prints a link with the operator's token after '#': the browser never sends the
  // fragment; the page trades it for a session once and drops it from the address bar
  const fromLink = new URLSearchParams(location.hash.slice(1)).get("token");
  if (fromLink) {
    history.replaceState(null, "", location.pathname);
    await tradeToken(fromLink).catch(() => undefined);
  }
  const session = await currentSession().catch(() => null);
  if (session) {
    store.update({ session });
    await start(store);
    return;
  }
  askForToken($<HTMLFormElement>("signin"), (s) => { store.update({ session: s }); void start(store); });
}

void boot();
