// The live feed: /api/v1/stream over a WebSocket (the session cookie authenticates it).  When no
// frame has come for STALE_MS, or the socket closes, the feed says "disconnected" and tries again
// every RETRY_MS, without a reload; it resumes the event log after the last event it had.

import type { StreamFrame } from "./types";

const STALE_MS = 1000;     // the stream runs at 10 Hz: a second without a frame is a lost station
const RETRY_MS = 1000;

export type Link = "connecting" | "live" | "disconnected" | "signed_out";

export class Stream {
  private ws: WebSocket | null = null;
  private lastFrameAt = 0;
  private lastSeq: number | null = null;
  private link: Link = "connecting";
  private retry: number | undefined;

  constructor(private readonly onFrame: (f: StreamFrame) => void,
              private readonly onLink: (l: Link, why: string) => void) {
    window.setInterval(() => this.watch(), 250);
  }

  /** Resume the event log after ``seq`` (the events the page already has). */
  resumeAfter(seq: number): void { this.lastSeq = seq; }

  start(): void {
    window.clearTimeout(this.retry);
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    const after = this.lastSeq === null ? "" : `?after=${this.lastSeq}`;
    const ws = new WebSocket(`${scheme}://${location.host}/api/v1/stream${after}`);
    this.ws = ws;
    ws.onmessage = (msg) => {
      const frame = JSON.parse(msg.data as string) as StreamFrame;
      this.lastFrameAt = performance.now();
      if (frame.events.length) this.lastSeq = frame.events[frame.events.length - 1].seq;
      this.setLink("live", "");
      this.onFrame(frame);
    };
    ws.onclose = (ev) => {
      if (this.ws !== ws) return;
      this.ws = null;
      // 1008: the API refused the socket (the session ended): signing in again is the way back
      if (ev.code === 1008) this.setLink("signed_out", ev.reason || "the session is no longer valid");
      else this.setLink("disconnected", "the station does not answer");
      if (ev.code !== 1008) this.retry = window.setTimeout(() => this.start(), RETRY_MS);
    };
  }

  private watch(): void {
    if (this.link === "live" && performance.now() - this.lastFrameAt > STALE_MS) {
      this.setLink("disconnected", `no update for ${(STALE_MS / 1000).toFixed(0)} s`);
      const ws = this.ws;
      this.ws = null;
      ws?.close();
      this.retry = window.setTimeout(() => this.start(), RETRY_MS);
    }
  }

  private setLink(l: Link, why: string): void {
    if (l !== this.link) {
      this.link = l;
      this.onLink(l, why);
    }
  }
}
