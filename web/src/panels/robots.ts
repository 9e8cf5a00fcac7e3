// The robots by id beside the map: role, automaton state, link and watchdog, slot error,
// driver and battery; a robot in trouble is marked and says why.  A click finds it on the map.
// A robot out of the group for a driver fault has a Rejoin button (POST /robots/{id}/rejoin); a
// board that runs another version than the station is marked (docs/deploy.md).

import { ApiError, send } from "../api/client";
import type { Robot } from "../api/types";
import { robotProblem } from "../map/layers/robots";
import type { Store } from "../state/store";

// A board that runs another version than the station: it works (same wire schema), but say so.
function versionNote(r: Robot, stationVersion: string | undefined): string {
  if (r.version_status !== "differs") return "";
  return `<div class="version">version ${r.agent_version} (station ${stationVersion ?? "?"}): deploy again</div>`;
}

function row(r: Robot, stationVersion: string | undefined): string {
  const problem = robotProblem(r);
  const err = r.slot_error_m == null ? "–" : `${r.slot_error_m.toFixed(2)} m`;
  const battery = r.battery_pct != null ? ` · ${Math.round(r.battery_pct)} %`
    : r.battery_v != null ? ` · ${r.battery_v.toFixed(1)} V` : "";
  const driver = r.driver && r.driver !== "sim" ? ` · ${r.driver}` : "";
  return `<b>${r.robot_id}</b> ${r.role ?? "?"} · ${r.automaton ?? "?"} · slot ${err}${driver}${battery}` +
    (problem ? `<div class="why">⚠ ${problem}</div>` : "") + versionNote(r, stationVersion);
}

function rejoinButton(r: Robot, canCommand: boolean, say: (text: string, bad?: boolean) => void): HTMLButtonElement {
  const b = document.createElement("button");
  b.textContent = "Rejoin";
  b.className = "rejoin";
  b.dataset.rejoin = r.robot_id;
  b.disabled = !canCommand;
  b.title = canCommand ? `ask ${r.robot_id} back into the group once its device is mended`
    : "a viewer cannot command (sign in as an operator)";
  b.onclick = async (ev) => {
    ev.stopPropagation();            // not a click to find it on the map
    try {
      await send(`/robots/${encodeURIComponent(r.robot_id)}/rejoin`);
      say(`rejoin ${r.robot_id}: asked`);
    } catch (e) {
      say(e instanceof ApiError ? `rejoin ${r.robot_id} refused: ${e.message}` : String(e), true);
    }
  };
  return b;
}

export function mountRobotList(el: HTMLElement, store: Store, find: (id: string) => void,
                               say: (text: string, bad?: boolean) => void = () => {}): void {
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
      const html = row(r, s.fleet?.station_version);
      const wantsButton = Boolean(r.benched) && r.online;
      const key = `${html}|${wantsButton}|${store.canCommand}`;
      if (li.dataset.key !== key) {
        li.innerHTML = html;
        if (wantsButton) li.appendChild(rejoinButton(r, store.canCommand, say));
        li.dataset.key = key;
      }
      li.classList.toggle("trouble", robotProblem(r) !== null);
      el.appendChild(li);          // keeps the sorted order
    }
    for (const [id, li] of items) if (!seen.has(id)) { li.remove(); items.delete(id); }
  });
}
