// Start, pause, resume, stop: each enabled only in the coordinator states where the station
// accepts it, with the reason in its tooltip when it is not (the API's 409 says the same).

import { ApiError, send } from "../api/client";
import type { Store } from "../state/store";

interface Action { name: string; label: string; allowed: string[]; why: string }

export const ACTIONS: Action[] = [
  { name: "start", label: "Start", allowed: ["initial"], why: "start is for a mission not under way (initial)" },
  { name: "pause", label: "Pause", allowed: ["reform", "keep_formation"], why: "only a group under way pauses" },
  { name: "resume", label: "Resume", allowed: ["stop"], why: "only a paused mission resumes (stop)" },
  { name: "stop", label: "Stop", allowed: ["initial", "reform", "keep_formation", "stop"], why: "" },
];

export function mountMissionControls(el: HTMLElement, store: Store, say: (text: string, bad?: boolean) => void): void {
  const buttons = ACTIONS.map((a) => {
    const b = document.createElement("button");
    b.textContent = a.label;
    b.dataset.action = a.name;
    b.onclick = async () => {
      try {
        await send(`/mission/${a.name}`);
        say(`${a.label.toLowerCase()}: done`);
      } catch (e) {
        say(e instanceof ApiError ? `${a.label.toLowerCase()} refused: ${e.message}` : String(e), true);
      }
    };
    el.appendChild(b);
    return { a, b };
  });
  store.subscribe((s) => {
    const state = s.fleet?.coordinator_state ?? "";
    for (const { a, b } of buttons) {
      const reason = !store.canCommand ? "a viewer cannot command (sign in as an operator)"
        : s.link !== "live" ? "the station is not connected"
        : !a.allowed.includes(state) ? `${a.why}; the mission is ${state}` : "";
      b.disabled = reason !== "";
      b.title = reason || `${a.label} the mission`;
    }
  });
}
