// The drone map's raster layers as image overlays in the world frame: the mosaic, the inflated
// occupancy grid and the leader's lidar map.  A new image is loaded off-screen and swapped in
// once it has arrived, so the layer never blinks; it is fetched again only when the map's
// version moves on (every MAP_POLL_MS at most).

import * as L from "leaflet";
import { API, get } from "../../api/client";
import type { MapMeta, Obstacle } from "../../api/types";
import { ll, RASTER_PANE } from "../view";

const MAP_POLL_MS = 2000;

class SwappedImage {
  readonly overlay: L.ImageOverlay;
  constructor(opacity: number, className: string) {
    this.overlay = L.imageOverlay("data:,", L.latLngBounds(ll(0, 0), ll(0, 0)), { opacity, className,
                                                                                   interactive: false, pane: RASTER_PANE });
  }
  /** Load ``url`` off-screen; when it is there, show it over ``box`` (x0, y0, x1, y1 m) or the box ``fit`` gives. */
  swap(url: string, box: [number, number, number, number] | ((img: HTMLImageElement) => [number, number, number, number])): void {
    const img = new Image();
    img.onload = () => {
      const [x0, y0, x1, y1] = typeof box === "function" ? box(img) : box;
      this.overlay.setBounds(L.latLngBounds(ll(x0, y0), ll(x1, y1)));
      this.overlay.setUrl(url);
    };
    img.src = url;
  }
}

/** The lidar map (ROS map_server greys: 0 occupied, 254 free, 205 unknown) as a picture with
 *  unknown cells transparent, free ones a faint blue and occupied ones dark, as an object URL. */
async function lidarColours(png: Blob): Promise<string> {
  const bitmap = await createImageBitmap(png);
  const canvas = document.createElement("canvas");
  canvas.width = bitmap.width; canvas.height = bitmap.height;
  const ctx = canvas.getContext("2d")!;
  ctx.drawImage(bitmap, 0, 0);
  const img = ctx.getImageData(0, 0, canvas.width, canvas.height);
  const px = img.data;
  for (let i = 0; i < px.length; i += 4) {
    const v = px[i];
    if (v < 100) { px[i] = 33; px[i + 1] = 37; px[i + 2] = 41; px[i + 3] = 255; }        // occupied
    else if (v > 230) { px[i] = 116; px[i + 1] = 192; px[i + 2] = 252; px[i + 3] = 45; } // free
    else px[i + 3] = 0;                                                                  // unknown
  }
  ctx.putImageData(img, 0, 0);
  const blob = await new Promise<Blob>((done) => canvas.toBlob((b) => done(b!), "image/png"));
  return URL.createObjectURL(blob);
}

export class MapImagesLayer {
  readonly mosaic = new SwappedImage(1.0, "layer-mosaic");
  readonly occupancy = new SwappedImage(0.45, "layer-occupancy");
  readonly lidar = new SwappedImage(1.0, "layer-lidar");
  readonly obstacles = L.layerGroup();
  private version = -1;
  meta: MapMeta | null = null;

  start(onMeta: (m: MapMeta | null) => void): void {
    const poll = async () => {
      try {
        const meta = await get<MapMeta>("/map");
        this.meta = meta;
        onMeta(meta);
        if (meta.available && meta.version !== this.version) {
          this.version = meta.version;
          this.refresh(meta);
        }
        this.refreshLidar();
      } catch {
        onMeta(null);       // no mapping, or the station is away: the layers keep the last picture
      }
      window.setTimeout(poll, MAP_POLL_MS);
    };
    void poll();
  }

  private refresh(meta: MapMeta): void {
    const v = meta.version;
    if (meta.mosaic) this.mosaic.swap(`${API}/map/mosaic.png?v=${v}`, meta.mosaic.extent_m);
    const o = meta.occupancy;
    if (o) this.occupancy.swap(`${API}/map/occupancy.png?v=${v}`,
                               [o.x0_m, o.y0_m, o.x0_m + o.width * o.res_m, o.y0_m + o.height * o.res_m]);
    void get<{ obstacles: Obstacle[] }>("/map/obstacles").then(({ obstacles }) => {
      this.obstacles.clearLayers();
      for (const ob of obstacles) {
        L.polygon(ob.polygon_m.map(([x, y]) => ll(x, y)), { color: "#c92a2a", weight: 2, fillOpacity: 0.15,
                                                               interactive: false }).addTo(this.obstacles);
      }
    }).catch(() => undefined);
  }

  private lidarUrl = "";

  private async refreshLidar(): Promise<void> {
    // one GET: the image, and its place in the headers (resolution, the lower-left corner)
    const res = await fetch(`${API}/map/local`, { credentials: "same-origin", cache: "no-store" }).catch(() => null);
    if (!res || !res.ok) return;
    const r = Number(res.headers.get("X-Map-Resolution"));
    const [x0, y0] = (res.headers.get("X-Map-Origin") ?? "0,0").split(",").map(Number);
    const url = await lidarColours(await res.blob());
    const previous = this.lidarUrl;
    this.lidarUrl = url;
    this.lidar.swap(url, (img) => [x0, y0, x0 + img.naturalWidth * r, y0 + img.naturalHeight * r]);
    if (previous) window.setTimeout(() => URL.revokeObjectURL(previous), 5000);
  }
}
