// The drone: take off and escort the group, survey a rectangle drawn on the map, return to
// launch, land; with its link, mode, altitude, battery and what it is doing (or the failsafe it
// reports) beside the buttons.  Taking off needs the operator's consent in the request
// (arm_and_takeoff), which each button gives as it says.

import * as L from "leaflet";
import { ApiError, send } from "../api/client";
import type { Drone, Point } from "../api/types";
import type { Store } from "../state/store";

const SURVEY_ALT_M = 20;

export function droneStatus(d: Drone | null): string {
  if (!d) return "no drone configured";
  const bits = [`link ${d.link}`, d.mode ?? "mode ?", d.armed ? "armed" : "disarmed",
                d.alt_m == null ? "" : `${d.alt_m.toFixed(1)} m`, d.battery_pct == null ? "" : `battery ${d.battery_pct} %`,
                d.phase ? `${d.behaviour} (${d.phase.replace(/_/g, " ")})` : d.behaviour, d.progress];
  return bits.filter(Boolean).join(" · ") + (d.last_error ? ` — ${d.last_error}` : "");
}

/** ``drawing()``: the operator is drawing a survey area, so a click on the map is not a goal. */
export interface DroneControls { drawing(): boolean }

export function mountDroneControls(el: HTMLElement, status: HTMLElement, map: L.Map, store: Store,
                                   say: (t: string, bad?: boolean) => void): DroneControls {
  const act = async (path: string, body: unknown, what: string) => {
    try {
      await send(path, body);
      say(`drone: ${what}`);
    } catch (e) {
      say(e instanceof ApiError ? `drone ${what} refused: ${e.message}` : String(e), true);
    }
  };
  const button = (label: string, title: string, onclick: () => void) => {
    const b = document.createElement("button");
    b.textContent = label; b.title = title; b.onclick = onclick;
    el.appendChild(b);
    return b;
  };
  const buttons = [
    button("Escort", "take off if landed and follow the group", () => void act("/drone/escort", { arm_and_takeoff: true }, "escort")),
    button("Survey…", "draw the area on the map (press, drag, release); the drone takes off if landed", () => drawSurvey()),
    button("Return", "return to launch", () => void act("/drone/rtl", {}, "return to launch")),
    button("Land", "land where it is", () => void act("/drone/land", {}, "land")),
  ];

  let drawing: L.Rectangle | null = null;
  let drawingUntil = 0;      // the click that ends the drawing comes after its mouseup
  const drawSurvey = () => {
    drawingUntil = Infinity;
    say("survey: press and drag on the map to draw the area");
    map.dragging.disable();
    map.getContainer().style.cursor = "crosshair";
    map.once("mousedown", (down: L.LeafletMouseEvent) => {
      const a = down.latlng;
      drawing = L.rectangle(L.latLngBounds(a, a), { color: "#0b7285", weight: 2, dashArray: "6 4" }).addTo(map);
      const move = (ev: L.LeafletMouseEvent) => drawing?.setBounds(L.latLngBounds(a, ev.latlng));
      map.on("mousemove", move);
      map.once("mouseup", (up: L.LeafletMouseEvent) => {
        drawingUntil = performance.now() + 500;
        map.off("mousemove", move);
        map.dragging.enable();
        map.getContainer().style.cursor = "";
        const b = L.latLngBounds(a, up.latlng);
        window.setTimeout(() => { if (drawing) { map.removeLayer(drawing); drawing = null; } }, 4000);
        const area: Point[] = [b.getSouthWest(), b.getSouthEast(), b.getNorthEast(), b.getNorthWest()]
          .map((p) => ({ x_m: p.lng, y_m: p.lat }));
        void act("/drone/survey", { area, alt_m: SURVEY_ALT_M, arm_and_takeoff: true }, "survey");
      });
    });
  };

  store.subscribe((s) => {
    const d = s.fleet?.drone ?? null;
    status.textContent = droneStatus(d);
    const why = !store.canCommand ? "a viewer cannot command" : !d ? "no drone configured"
      : d.link !== "connected" ? `the drone's link is ${d.link}` : "";
    for (const b of buttons) {
      b.disabled = why !== "";
      if (why) b.title = why;
    }
  });
  return { drawing: () => performance.now() < drawingUntil };
}
