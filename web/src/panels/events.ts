// The station's event log, newest first: coordinator transitions, re-plans, refusals, robots
// lost and back, watchdog stops, formation changes, drone failsafes, each with its time (the
// fleet's clock: simulated time in simulation).  The log comes from GET /events at sign-in and
// then from the stream.

import type { StationEvent } from "../api/types";
import type { Store } from "../state/store";

const SHOWN = 200;

export function mountEvents(el: HTMLElement, store: Store): void {
  let shownSeq = -1;
  store.subscribe((s) => {
    const last = s.events[s.events.length - 1];
    if (!last || last.seq === shownSeq) return;
    shownSeq = last.seq;
    el.replaceChildren(...s.events.slice(-SHOWN).reverse().map((e: StationEvent) => {
      const li = document.createElement("li");
      li.className = `event level-${e.level}`;
      li.dataset.kind = e.kind;
      li.textContent = `${e.stamp_s.toFixed(1)} s  ${e.summary}`;
      return li;
    }));
  });
}
