// The map in the station's world frame: Leaflet with its flat CRS, one map unit = one metre
// (latitude = y north, longitude = x east), so distances, the scale bar and the API's
// coordinates agree.  Each layer lives in map/layers/ and is switched in the layer control.

import * as L from "leaflet";

export const RASTER_PANE = "rasters";

/** A world point (metres) as Leaflet's LatLng. */
export function ll(x: number, y: number): L.LatLng { return L.latLng(y, x); }

export interface MapView {
  map: L.Map;
  /** Register a layer under a name in the layer switcher (on by default unless ``off``). */
  addLayer(name: string, layer: L.Layer, off?: boolean): void;
}

export function createMap(el: HTMLElement): MapView {
  const map = L.map(el, {
    crs: L.CRS.Simple, minZoom: -3, maxZoom: 6, zoomSnap: 0.25, attributionControl: false,
    preferCanvas: true, keyboard: false,       // keys belong to the page (the e-stop), not the map
  });
  // the rasters (mosaic, occupancy, lidar map) below every vector layer, whatever order they load in
  map.createPane(RASTER_PANE).style.zIndex = "350";
  map.setView(ll(0, 0), 3);
  L.control.scale({ metric: true, imperial: false, maxWidth: 160 }).addTo(map);
  const switcher = L.control.layers(undefined, {}, { collapsed: false, position: "topright" }).addTo(map);
  return {
    map,
    addLayer(name, layer, off = false) {
      switcher.addOverlay(layer, name);
      if (!off) layer.addTo(map);
    },
  };
}
