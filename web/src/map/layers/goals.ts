// The goals A, B, C ... in order: reached (grey), current (filled), queued (outlined), joined by
// a thin line; an operator drags a queued goal to move it.  A refused goal stays on the map for a
// while, red, with the API's reason beside it.

import * as L from "leaflet";
import type { Mission, Point } from "../../api/types";
import { ll } from "../view";

export function goalLetter(k: number): string {
  let s = "";
  for (let n = k; n >= 0; n = Math.floor(n / 26) - 1) s = String.fromCharCode(65 + (n % 26)) + s;
  return s;
}

export type GoalState = "reached" | "current" | "queued";

export function goalState(m: Mission, k: number): GoalState {
  if (k < m.current_goal_index || (k === m.current_goal_index && m.goals_reached > k)) return "reached";
  return k === m.current_goal_index && m.state !== "initial" ? "current" : "queued";
}

export class GoalsLayer {
  readonly group = L.layerGroup();
  private markers: L.Marker[] = [];
  private line = L.polyline([], { color: "#2b8a3e", weight: 1, dashArray: "2 4" }).addTo(this.group);
  private key = "";
  private dragging = false;          // no redraw under the operator's hand

  constructor(private readonly onMove: (k: number, to: Point) => void, private readonly editable: () => boolean) {}

  draw(m: Mission): void {
    const key = JSON.stringify([m.goals, m.current_goal_index, m.goals_reached, m.state, this.editable()]);
    if (key === this.key || this.dragging) return;
    this.key = key;
    for (const mk of this.markers) this.group.removeLayer(mk);
    this.markers = m.goals.map((g, k) => {
      const state = goalState(m, k);
      const icon = L.divIcon({ className: `goal goal-${state}`, html: goalLetter(k), iconSize: [22, 22] });
      const mk = L.marker(ll(g.x_m, g.y_m), { icon, draggable: state === "queued" && this.editable(),
                                              keyboard: false, title: `goal ${goalLetter(k)}: ${state}` });
      mk.on("dragstart", () => { this.dragging = true; });
      mk.on("dragend", () => {
        this.dragging = false;
        const p = mk.getLatLng();
        this.onMove(k, { x_m: p.lng, y_m: p.lat });
      });
      mk.on("click", (e) => L.DomEvent.stopPropagation(e));
      return mk.addTo(this.group);
    });
    this.line.setLatLngs(m.goals.map((g) => ll(g.x_m, g.y_m)));
  }

  /** Show a refused goal at ``p`` with the API's ``reason`` for a while. */
  refused(p: Point, reason: string): void {
    const mk = L.circleMarker(ll(p.x_m, p.y_m), { radius: 8, color: "#e03131", weight: 3, fillOpacity: 0.2 })
      .bindTooltip(`refused: ${reason}`, { permanent: true, direction: "top", className: "goal-refused" })
      .addTo(this.group);
    window.setTimeout(() => this.group.removeLayer(mk), 12000);
  }
}
