// The e-stop: always on screen, and the Escape key from anywhere on the page.  It posts the
// group stop straight away, before anything else the page is doing, and again if the first
// request fails; the API's stop is allowed in every state.

import { send } from "../api/client";
import type { Store } from "../state/store";

export const ESTOP_KEY = "Escape";

export function mountEstop(button: HTMLButtonElement, store: Store, say: (text: string, bad?: boolean) => void): void {
  const stop = async (tries = 3): Promise<void> => {
    try {
      await send("/mission/stop");
      say("E-STOP: every robot told to stop");
    } catch (e) {
      if (tries > 1) return stop(tries - 1);
      say(`E-STOP could not reach the station: ${e}`, true);
    }
  };
  button.onclick = () => void stop();
  window.addEventListener("keydown", (ev) => {
    if (ev.key === ESTOP_KEY && store.canCommand) { ev.preventDefault(); void stop(); }
  }, { capture: true });
  store.subscribe(() => {
    button.disabled = !store.canCommand;
    button.title = store.canCommand ? `stop every robot now (key: ${ESTOP_KEY})` : "a viewer cannot command";
  });
}
