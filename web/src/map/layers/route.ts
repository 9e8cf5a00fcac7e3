// The leader's planned route; at each re-plan the old route stays for a while, fading.

import * as L from "leaflet";
import type { Point } from "../../api/types";
import { ll } from "../view";

const FADE_MS = 15000;

export class RouteLayer {
  readonly group = L.layerGroup();
  private current = L.polyline([], { color: "#7048e8", weight: 3 }).addTo(this.group);
  private key = "";
  private old: { line: L.Polyline; at: number }[] = [];

  draw(route: Point[], leader: Point | null): void {
    const key = route.map((p) => `${p.x_m.toFixed(2)},${p.y_m.toFixed(2)}`).join(";");
    if (key !== this.key) {
      if (this.key && route.length) {
        const ghost = L.polyline(this.current.getLatLngs() as L.LatLng[], { color: "#7048e8", weight: 2,
                                 dashArray: "6 6", opacity: 0.6 }).addTo(this.group);
        this.old.push({ line: ghost, at: performance.now() });
      }
      this.key = key;
    }
    const pts = route.map((p) => ll(p.x_m, p.y_m));
    this.current.setLatLngs(leader && pts.length ? [ll(leader.x_m, leader.y_m), ...pts] : pts);
    const now = performance.now();
    this.old = this.old.filter(({ line, at }) => {
      const age = (now - at) / FADE_MS;
      if (age >= 1) { this.group.removeLayer(line); return false; }
      line.setStyle({ opacity: 0.6 * (1 - age) });
      return true;
    });
  }
}
