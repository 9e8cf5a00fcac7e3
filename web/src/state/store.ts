// The page's state: the newest stream frame, the station's link, who is signed in, and the
// events so far (bounded).  Views subscribe and draw from it; nothing else holds fleet data.

import type { Fleet, Session, StationEvent } from "../api/types";
import type { Link } from "../api/stream";

export const EVENTS_KEPT = 500;
const APPLY_KEPT = 1000;

export interface State {
  fleet: Fleet | null;
  link: Link;
  linkWhy: string;
  session: Session | null;
  events: StationEvent[];
}

type Listener = (s: State) => void;

export class Store {
  readonly state: State = { fleet: null, link: "connecting", linkWhy: "", session: null, events: [] };
  private listeners: Listener[] = [];
  private pending = false;
  /** How long each redraw took (ms, the newest APPLY_KEPT) and the stream frames taken: for `make bench`. */
  readonly applyMs: number[] = [];
  framesIn = 0;

  subscribe(fn: Listener): void { this.listeners.push(fn); }

  update(patch: Partial<State>, newEvents: StationEvent[] = []): void {
    Object.assign(this.state, patch);
    if (patch.fleet) this.framesIn++;
    if (newEvents.length) {
      const all = this.state.events.concat(newEvents);
      this.state.events = all.length > EVENTS_KEPT ? all.slice(all.length - EVENTS_KEPT) : all;
    }
    // one redraw per animation frame, however many frames arrived meanwhile
    if (!this.pending) {
      this.pending = true;
      requestAnimationFrame(() => {
        this.pending = false;
        const t0 = performance.now();
        for (const fn of this.listeners) fn(this.state);
        this.applyMs.push(performance.now() - t0);
        if (this.applyMs.length > APPLY_KEPT) this.applyMs.shift();
      });
    }
  }

  get canCommand(): boolean { return this.state.session?.role === "operator"; }
}
