// The drone camera's newest frame (GET /camera/latest.jpg), the robots' markers it recognised
// outlined and named.  Fetched every CAMERA_POLL_MS while the panel is open, swapped in once
// loaded.

import { API } from "../api/client";

const CAMERA_POLL_MS = 1000;

export function mountCamera(img: HTMLImageElement, details: HTMLDetailsElement, caption: HTMLElement): void {
  let previous = "";
  const poll = async () => {
    if (details.open) {
      const res = await fetch(`${API}/camera/latest.jpg`, { credentials: "same-origin", cache: "no-store" })
        .catch(() => null);
      if (res && res.ok) {
        const url = URL.createObjectURL(await res.blob());
        img.onload = () => { if (previous) URL.revokeObjectURL(previous); previous = url; };
        img.src = url;
        caption.textContent = `frame ${res.headers.get("X-Frame-Seq")} at t = ${Number(res.headers.get("X-Frame-Stamp")).toFixed(1)} s`;
      } else if (res) {
        caption.textContent = res.status === 404 ? "no camera frame yet" : `camera: ${res.status}`;
      }
    }
    window.setTimeout(poll, CAMERA_POLL_MS);
  };
  void poll();
}
