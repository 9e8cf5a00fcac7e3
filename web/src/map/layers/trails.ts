// The path each robot has driven: its positions, one point per TRAIL_STEP_M, the last TRAIL_POINTS.

import * as L from "leaflet";
import type { Robot } from "../../api/types";
import { ll } from "../view";

const TRAIL_STEP_M = 0.25;
const TRAIL_POINTS = 2000;

export class TrailsLayer {
  readonly group = L.layerGroup();
  private trails = new Map<string, { line: L.Polyline; pts: L.LatLng[] }>();

  draw(robots: Robot[]): void {
    for (const r of robots) {
      if (!r.pose) continue;
      const p = ll(r.pose.x_m, r.pose.y_m);
      let t = this.trails.get(r.robot_id);
      if (!t) {
        const colour = r.role === "leader" ? "#d9480f" : "#1c7ed6";
        t = { line: L.polyline([], { color: colour, weight: 1.5, opacity: 0.5 }).addTo(this.group), pts: [] };
        this.trails.set(r.robot_id, t);
      }
      const last = t.pts[t.pts.length - 1];
      if (!last || Math.hypot(last.lat - p.lat, last.lng - p.lng) >= TRAIL_STEP_M) {
        t.pts.push(p);
        if (t.pts.length > TRAIL_POINTS) t.pts.shift();
        t.line.setLatLngs(t.pts);
      }
    }
  }
}
