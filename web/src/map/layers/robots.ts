// The robots: a disc with a heading tick, coloured by role, ringed red when it holds itself or
// is offline (with why in its tooltip); its formation slot as a dashed ring, with a dashed line to
// it (while re-forming: the straight line to the slot it re-forms to).

import * as L from "leaflet";
import type { Robot } from "../../api/types";
import { ll } from "../view";

const ROBOT_RADIUS_M = 0.3;

export function robotProblem(r: Robot): string | null {
  if (!r.online) return "offline: its link to the station is lost";
  if (r.incompatible) return `refused: it runs ${r.incompatible}; deploy a compatible version to it`;
  if (r.benched) return `out of the group: ${r.benched}` + (r.rejoin_asked ? " (asked back)" : "");
  if (r.halt && r.halt !== "none") return `holds itself: ${r.halt.replace(/_/g, " ")}`;
  return null;
}

export class RobotsLayer {
  readonly group = L.layerGroup();
  readonly slots = L.layerGroup();
  private drawn = new Map<string, { body: L.Circle; nose: L.Polyline; label: L.Tooltip; slot: L.Polyline; ring: L.Circle }>();

  draw(robots: Robot[]): void {
    const seen = new Set<string>();
    for (const r of robots) {
      if (!r.pose) continue;
      seen.add(r.robot_id);
      const { x_m: x, y_m: y, yaw_rad: yaw } = r.pose;
      const nose = [ll(x, y), ll(x + 0.6 * Math.cos(yaw), y + 0.6 * Math.sin(yaw))];
      const problem = robotProblem(r);
      const colour = r.role === "leader" ? "#d9480f" : "#1c7ed6";
      const style = { color: problem ? "#e03131" : "#212529", weight: problem ? 4 : 1.5, fillColor: colour,
                      fillOpacity: r.online ? 0.9 : 0.35 };
      const text = `${r.robot_id}${problem ? " ⚠" : ""}`;
      let d = this.drawn.get(r.robot_id);
      if (!d) {
        const body = L.circle(ll(x, y), { radius: ROBOT_RADIUS_M, ...style }).addTo(this.group);
        const label = L.tooltip({ permanent: true, direction: "right", offset: [8, 0], className: "robot-label" });
        body.bindTooltip(label);
        d = { body, label, nose: L.polyline(nose, { color: "#212529", weight: 2 }).addTo(this.group),
              slot: L.polyline([], { color: "#495057", weight: 1, dashArray: "3 4" }).addTo(this.slots),
              ring: L.circle(ll(x, y), { radius: ROBOT_RADIUS_M, color: "#495057", weight: 1, fill: false,
                                         dashArray: "2 3", interactive: false }) };
        this.drawn.set(r.robot_id, d);
      }
      d.body.setLatLng(ll(x, y));
      d.body.setStyle(style);
      d.nose.setLatLngs(nose);
      d.label.setContent(text);
      d.body.getElement?.()?.setAttribute("data-robot", r.robot_id);
      d.slot.setLatLngs(r.slot ? [ll(x, y), ll(r.slot.x_m, r.slot.y_m)] : []);
      if (r.slot) { d.ring.setLatLng(ll(r.slot.x_m, r.slot.y_m)); this.slots.addLayer(d.ring); }
      else this.slots.removeLayer(d.ring);
    }
    for (const [id, d] of this.drawn) {
      if (!seen.has(id)) {
        this.group.removeLayer(d.body); this.group.removeLayer(d.nose);
        this.slots.removeLayer(d.slot); this.slots.removeLayer(d.ring);
        this.drawn.delete(id);
      }
    }
  }

  position(id: string): L.LatLng | null { return this.drawn.get(id)?.body.getLatLng() ?? null; }
}
