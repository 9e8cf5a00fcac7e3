// Sign-in: the token is traded once for the station's session cookie (POST /api/v1/session;
// HttpOnly, so the page never holds it).  GET /api/v1/session says who is signed in and until
// when; with authentication off (loopback only) there is nothing to sign in to.

import { ApiError, get, send } from "../api/client";
import type { Session } from "../api/types";

export async function currentSession(): Promise<Session | null> {
  try {
    return await get<Session>("/session");
  } catch (e) {
    if (e instanceof ApiError && e.status === 401) return null;
    throw e;
  }
}

/** Trade a token for the session cookie. */
export async function tradeToken(token: string): Promise<Session> {
  return send<Session>("/session", { token });
}

/** Show the sign-in form until a token is accepted. */
export function askForToken(form: HTMLFormElement, onSignedIn: (s: Session) => void): void {
  const input = form.querySelector("input") as HTMLInputElement;
  const error = form.querySelector(".error") as HTMLElement;
  form.hidden = false;
  input.focus();
  form.onsubmit = async (ev) => {
    ev.preventDefault();
    try {
      const s = await tradeToken(input.value.trim());
      input.value = "";
      form.hidden = true;
      onSignedIn(s);
    } catch (e) {
      error.textContent = e instanceof ApiError ? e.message : `the station does not answer: ${e}`;
    }
  };
}

export async function signOut(): Promise<void> {
  await send("/session", {}, "DELETE");
  location.reload();
}
