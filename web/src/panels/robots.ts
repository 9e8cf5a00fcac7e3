// The robots by id beside the map: role, automaton state, link and watchdog, slot error,
// battery; a robot in trouble is marked and says why.  A click finds it on the map.

import type { Robot } from "../api/types";
import { robotProblem } from "../map/layers/robots";
import type { Store } from "../state/store";

function row(r: Robot): string {
  const problem = robotProblem(r);
  const err = r.slot_error_m == null ? "–" : `${r.slot_error_m.toFixed(2)} m`;
  const battery = r.battery_pct == null ? "" : ` · ${r.battery_pct} %`;
  return `<b>${r.robot_id}</b> ${r.role ?? "?"} · ${r.automaton ?? "?"} · slot ${err}${battery}` +
    (problem ? `<div class="why">⚠ ${problem}</div>` : "");
}

export function mountRobotList(el: HTMLElement, store: Store, find: (id: string) => void): void {
  const items = new Map<string, HTMLLIElement>();
  store.subscribe((s) => {
    const robots = [...(s.fleet?.robots ?? [])].sort((a, b) => a.robot_id.localeCompare(b.robot_id, undefined,
                                                                                        { numeric: true }));
    const seen = new Set<string>();
    for (const r of robots) {
      seen.add(r.robot_id);
      let li = items.get(r.robot_id);
      if (!li) {
        li = document.createElement("li");
        li.dataset.robot = r.robot_id;
        li.onclick = () => find(r.robot_id);
        items.set(r.robot_id, li);
      }
      const html = row(r);
      if (li.innerHTML !== html) li.innerHTML = html;
      li.classList.toggle("trouble", robotProblem(r) !== null);
      el.appendChild(li);          // keeps the sorted order
    }
    for (const [id, li] of items) if (!seen.has(id)) { li.remove(); items.delete(id); }
  });
}
