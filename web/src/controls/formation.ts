// The formation: auto, or a shape by name; each shape with its width and its Pólya count (the
// distinct configurations of the group in it, up to the shape's symmetry), from GET /formations.

import { ApiError, get, send } from "../api/client";
import type { Formations } from "../api/types";
import type { Store } from "../state/store";

export function mountFormation(select: HTMLSelectElement, store: Store, say: (t: string, bad?: boolean) => void): void {
  let shapes: Formations | null = null;
  const load = async () => {
    try {
      shapes = await get<Formations>("/formations");
    } catch { return; }
    const current = shapes.auto ? "auto" : shapes.current;
    select.replaceChildren(new Option("auto (from the room ahead)", "auto"), ...shapes.shapes.map((s) =>
      new Option(`${s.name}: ${s.width_m.toFixed(1)} m wide, ${s.configurations} configurations`, s.name)));
    select.value = current;
  };
  select.onchange = async () => {
    try {
      await send("/formation", { name: select.value });
      say(`formation: ${select.value}`);
    } catch (e) {
      say(e instanceof ApiError ? `formation refused: ${e.message}` : String(e), true);
    }
    void load();
  };
  let lastShape = "", lastCount = -1;
  store.subscribe((s) => {
    select.disabled = !store.canCommand || s.link !== "live";
    select.title = store.canCommand ? "the group's shape" : "a viewer cannot command";
    const n = s.fleet?.robots.filter((r) => r.online).length ?? 0;
    const shape = s.fleet?.mission.formation ?? "";
    if (shape !== lastShape || n !== lastCount) { lastShape = shape; lastCount = n; void load(); }
  });
}
