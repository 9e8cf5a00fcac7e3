"""Stop signals of a process that is already shutting down.

A process group's SIGTERM (or a terminal's Ctrl-C) reaches every process of a stack at once,
and a launcher then signals its children again.  A second signal that lands while Python
tears the interpreter down finds the default handler back in place (finalisation restores it
for Python handlers) and kills the process (exit -15), although it was stopping cleanly.
Once shutdown has begun, further SIGINT / SIGTERM are ignored: the process finishes its own
shutdown, and a launcher that loses patience still has SIGKILL.
"""
from __future__ import annotations

import signal

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def on_stop_signals(handler) -> None:
    """Call ``handler()`` on SIGINT and SIGTERM (from the main thread)."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda *_: handler())


def shutting_down() -> None:
    """From now on SIGINT and SIGTERM are ignored (call from the main thread as shutdown begins)."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
