// The REST client: every command goes through the public API that scripts use.  The session
// cookie (HttpOnly, set by POST /api/v1/session) goes with each request; no token is kept here.

export const API = "/api/v1";

/** An API error as fleetd sends it (ErrorOut): a code, a message, the field or state at fault. */
export class ApiError extends Error {
  constructor(readonly status: number, readonly code: string, message: string,
              readonly field: string | null = null, readonly state: string | null = null) {
    super(message);
  }
}

async function parse<T>(res: Response): Promise<T> {
  const text = await res.text();
  const body = text ? JSON.parse(text) : {};
  if (!res.ok) {
    throw new ApiError(res.status, body.error ?? String(res.status), body.message ?? res.statusText,
                       body.field ?? null, body.state ?? null);
  }
  return body as T;
}

export async function get<T>(path: string): Promise<T> {
  return parse<T>(await fetch(API + path, { credentials: "same-origin", cache: "no-store" }));
}

/** POST (or another method) with a JSON body: fleetd refuses anything that is not JSON, bodiless ones too. */
export async function send<T>(path: string, body: unknown = {}, method = "POST"): Promise<T> {
  return parse<T>(await fetch(API + path, {
    method, credentials: "same-origin", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
  }));
}
