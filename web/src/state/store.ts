// The page's state: the newest stream frame, the station's link, who is signed in, and the
// events so far (bounded).  Views subscribe and draw from it; nothing else holds fleet data.

import type { Fleet, Session, StationEvent } from "../api/types";
import type { Link } from "../api/stream";

export const EVENTS_KEPT = 500;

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

  subscribe(fn: Listener): void { this.listeners.push(fn); }

  update(patch: Partial<State>, newEvents: StationEvent[] = []): void {
    Object.assign(this.state, patch);
    if (newEvents.length) {
      const all = this.state.events.concat(newEvents);
      this.state.events = all.length > EVENTS_KEPT ? all.slice(all.length - EVENTS_KEPT) : all;
    }
    // one redraw per animation frame, however many frames arrived meanwhile
    if (!this.pending) {
      this.pending = true;
      requestAnimationFrame(() => {
        this.pending = false;
        for (const fn of this.listeners) fn(this.state);
      });
    }
  }

  get canCommand(): boolean { return this.state.session?.role === "operator"; }
}
