"""``fleetd bus-credentials``: the bus's certificate authority and members' certificates.

``fleetd bus-credentials --dir DIR --robots r1 r2 r3`` makes a new CA in DIR and a key and
certificate for ``station``, ``observer`` (tools that only listen) and each robot; ``--add ID``
issues one more member with DIR's CA (a new robot, a re-issued board, ``sim`` or ``drone``).  It
prints the ``[bus.tls]`` and ``[bus.access]`` tables each process's config needs.
"""
from __future__ import annotations

import argparse
import sys


def main(argv: list[str]) -> int:
    from fleetd.security.bus_credentials import BusCredentials

    ap = argparse.ArgumentParser(prog="fleetd bus-credentials",
                                 description="Make the bus's CA and certificates (docs/security.md).")
    ap.add_argument("--dir", required=True, help="where the files go (made mode 0700); keep ca.key on the station")
    ap.add_argument("--robots", nargs="+", required=True, help="the fleet's robot ids (each agent's identity)")
    ap.add_argument("--add", nargs="+", metavar="ID", help="issue these members with the directory's CA instead of a new CA")
    ap.add_argument("--with-sim", action="store_true", help="also a certificate for the simulator (sim)")
    args = ap.parse_args(argv)
    creds = BusCredentials(args.dir)
    try:
        if args.add:
            members = [creds.add(name) for name in args.add]
        else:
            members = creds.create(["station", "observer", *(["sim"] if args.with_sim else []), *args.robots])
    except ValueError as exc:
        print(f"fleetd bus-credentials: {exc}", file=sys.stderr)
        return 2
    robots = ", ".join(f'"{r}"' for r in args.robots)
    for m in members:
        print(f"# {m.name}: copy {creds.ca_certificate.name}, {m.certificate.name} and {m.private_key.name} to its "
              f"machine; in its config:\n[bus.tls]\nroot_ca_certificate = \"{creds.ca_certificate}\"\n"
              f"certificate = \"{m.certificate}\"\nprivate_key = \"{m.private_key}\"\n[bus.access]\nrobots = [{robots}]\n")
    return 0
