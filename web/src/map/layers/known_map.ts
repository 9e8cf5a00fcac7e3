// What the station knew beforehand (GET /map/known): the obstacles of its config, brown, named.
// With prior "bounds" or "none" there are none: the drone's and the lidar's maps find them.

import * as L from "leaflet";
import { get } from "../../api/client";
import { ll } from "../view";

interface Known { bounds_m: [number, number, number, number]; obstacles: { name: string; polygon_m: [number, number][] }[] }

export class KnownMapLayer {
  readonly group = L.layerGroup();

  async load(): Promise<void> {
    const known = await get<Known>("/map/known");
    this.group.clearLayers();
    for (const ob of known.obstacles) {
      L.polygon(ob.polygon_m.map(([x, y]) => ll(x, y)), { color: "#7f5539", weight: 2, fillColor: "#b08968",
                                                           fillOpacity: 0.5, interactive: false })
        .bindTooltip(ob.name, { permanent: false }).addTo(this.group);
    }
  }
}
