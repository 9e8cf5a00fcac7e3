// Editing the goals: a click on the map adds one, a drag moves it, the list deletes and
// reorders.  Every edit sends the whole queue of unreached goals (POST /mission/goals, which
// replaces them): the station checks each point and refuses the request naming the first bad
// one (`body.goals.N`), which is then shown on the map with the reason.

import { ApiError, send } from "../api/client";
import type { Mission, Point } from "../api/types";
import { goalLetter, goalState } from "../map/layers/goals";
import type { Store } from "../state/store";

export class GoalEditor {
  constructor(private readonly store: Store, private readonly onRefused: (p: Point, reason: string) => void,
              private readonly say: (text: string, bad?: boolean) => void) {}

  private mission(): Mission | null { return this.store.state.fleet?.mission ?? null; }

  /** The unreached goals (those a new list replaces) and the index of the first of them. */
  private queue(): { first: number; goals: Point[] } {
    const m = this.mission();
    if (!m) return { first: 0, goals: [] };
    const first = m.goals.findIndex((_, k) => goalState(m, k) !== "reached");
    return first < 0 ? { first: m.goals.length, goals: [] } : { first, goals: m.goals.slice(first) };
  }

  async add(p: Point): Promise<void> {
    const m = this.mission();
    // a finished mission starts a new list; otherwise the point goes on the end of the queue
    const goals = m && m.state === "initial" && m.goals_reached >= m.goals.length ? [] : this.queue().goals;
    await this.submit([...goals, p], goals.length, "added");
  }

  async move(k: number, to: Point): Promise<void> {
    const { first, goals } = this.queue();
    const next = goals.slice();
    next[k - first] = to;
    await this.submit(next, k - first, "moved");
  }

  async remove(k: number): Promise<void> {
    const { first, goals } = this.queue();
    const next = goals.filter((_, i) => i !== k - first);
    if (!next.length) { this.say("the last goal cannot be deleted: stop the mission instead", true); return; }
    await this.submit(next, -1, "deleted");
  }

  async swap(k: number, by: number): Promise<void> {
    const { first, goals } = this.queue();
    const i = k - first, j = i + by;
    if (j < 0 || j >= goals.length) return;
    const next = goals.slice();
    [next[i], next[j]] = [next[j], next[i]];
    await this.submit(next, -1, "reordered");
  }

  private async submit(goals: Point[], focus: number, what: string): Promise<void> {
    try {
      await send("/mission/goals", { goals, append: false });
      this.say(`goal ${what}`);
    } catch (e) {
      if (!(e instanceof ApiError)) { this.say(String(e), true); return; }
      const k = /^body\.goals\.(\d+)/.exec(e.field ?? "");
      const at = k ? goals[Number(k[1])] : goals[focus];
      if (at) this.onRefused(at, e.message);
      this.say(`goal refused: ${e.message}`, true);
    }
  }

  /** The goal list beside the map: letter, place, state, and (for an operator) delete and move buttons. */
  mountList(el: HTMLElement): void {
    let key = "";
    this.store.subscribe((s) => {
      const m = s.fleet?.mission;
      const k = JSON.stringify([m?.goals, m?.current_goal_index, m?.goals_reached, m?.state, this.store.canCommand]);
      if (!m || k === key) return;
      key = k;
      el.replaceChildren(...m.goals.map((g, i) => {
        const state = goalState(m, i);
        const li = document.createElement("li");
        li.className = `goal-item goal-${state}`;
        li.dataset.goal = goalLetter(i);
        li.innerHTML = `<b>${goalLetter(i)}</b> (${g.x_m.toFixed(1)}, ${g.y_m.toFixed(1)}) <i>${state}</i> `;
        if (state === "queued" && this.store.canCommand) {
          for (const [label, title, act] of [["↑", "earlier", () => this.swap(i, -1)], ["↓", "later", () => this.swap(i, 1)],
                                             ["✕", "delete", () => this.remove(i)]] as const) {
            const b = document.createElement("button");
            b.textContent = label; b.title = `${title} (goal ${goalLetter(i)})`; b.className = "small";
            b.onclick = () => void act();
            li.appendChild(b);
          }
        }
        return li;
      }));
    });
  }
}
