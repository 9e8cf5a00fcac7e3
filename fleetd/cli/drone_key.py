"""``fleetd drone-key FILE``: a new MAVLink 2 signing key (64 hex characters, mode 0600).

Point ``drone.signing_key_file`` at it and give the vehicle the same key (docs/drone.md: for
ArduPilot, the 32 bytes as the secret of a ``SETUP_SIGNING`` message sent over USB).
``--passphrase P`` makes the key the SHA-256 of P, the way MAVProxy's signing module derives
its key from a passphrase; without it the key is random.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import secrets
import sys


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="fleetd drone-key", description="Make a MAVLink 2 signing key.")
    ap.add_argument("file")
    ap.add_argument("--force", action="store_true", help="replace an existing file")
    ap.add_argument("--passphrase", help="derive the key as SHA-256 of this passphrase (as MAVProxy's signing does)")
    args = ap.parse_args(argv)
    flags = os.O_WRONLY | os.O_CREAT | (os.O_TRUNC if args.force else os.O_EXCL)
    try:
        fd = os.open(args.file, flags, 0o600)
    except FileExistsError:
        print(f"fleetd drone-key: {args.file} exists (--force replaces it, and the vehicle needs the new key)",
              file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"fleetd drone-key: {exc}", file=sys.stderr)
        return 2
    key = hashlib.sha256(args.passphrase.encode()).hexdigest() if args.passphrase else secrets.token_hex(32)
    with os.fdopen(fd, "w") as f:
        f.write(key + "\n")
    print(f"wrote {args.file}: set drone.signing_key_file = \"{args.file}\" and give the vehicle the same key")
    return 0
