// The drone: a triangle pointing along its heading, labelled with its mode and altitude, and its
// camera's footprint on the ground (the API's ``footprint_m``, when it knows the camera and the
// altitude).  Nothing is drawn while the station has no position for it.

import * as L from "leaflet";
import type { Drone } from "../../api/types";
import { ll } from "../view";

export class DroneLayer {
  readonly group = L.layerGroup();
  private body = L.polygon([[0, 0], [0, 1], [1, 0]], { color: "#0b7285", weight: 2, fillColor: "#15aabf",
                                                       fillOpacity: 0.8 });
  private footprint = L.polygon([[0, 0], [0, 1], [1, 0]], { color: "#0b7285", weight: 1, dashArray: "4 3",
                                                            fillOpacity: 0.05, interactive: false });
  private label = L.tooltip({ permanent: true, direction: "bottom", className: "drone-label" });

  constructor() { this.body.bindTooltip(this.label); }

  draw(d: Drone | null): void {
    const p = d?.position;
    if (!d || !p) {
      this.group.removeLayer(this.body);
      this.group.removeLayer(this.footprint);
      return;
    }
    const c = Math.cos(p.yaw_rad), s = Math.sin(p.yaw_rad);
    const at = (f: number, l: number) => ll(p.x_m + f * c - l * s, p.y_m + f * s + l * c);
    this.body.setLatLngs([at(1.2, 0), at(-0.8, 0.7), at(-0.4, 0), at(-0.8, -0.7)]);
    this.label.setLatLng(ll(p.x_m, p.y_m));        // a permanent tooltip does not follow new points by itself
    this.label.setContent(`drone ${d.mode ?? "?"} · ${d.alt_m == null ? "?" : d.alt_m.toFixed(0)} m` +
                          (d.link !== "connected" ? ` · link ${d.link}` : ""));
    const fp = (d as Drone & { footprint_m?: [number, number][] }).footprint_m;
    if (fp && fp.length >= 3) {
      this.footprint.setLatLngs(fp.map(([x, y]) => ll(x, y)));
      this.group.addLayer(this.footprint);
    } else {
      this.group.removeLayer(this.footprint);
    }
    if (!this.group.hasLayer(this.body)) {
      this.group.addLayer(this.body);
      this.body.openTooltip();
    }
  }
}
