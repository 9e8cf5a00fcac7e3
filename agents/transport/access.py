"""Who may publish what on a fleet's bus: the Zenoh access-control policy (pure).

Every process applies the same policy to what it receives (``ingress``), so a message is
refused by its receiver whoever relays it.  A fleet across machines runs the station as the
router and every other process as its client: the router applies the policy to what each
client sends (by the client's certificate) and sends nothing to a certificate that names no
member (a revoked board).  Subjects are certificate common names (`BusTls`):

=============  ==============================================================================
identity       may publish (``fleet/<f>/...``)
=============  ==============================================================================
``station``    ``robot/*/cmd``, ``robot/*/rejoin``, ``robot/*/camera_fix``, ``robot/*/slam_fix``, ``group/cmd``,
               ``station/heartbeat``; presence ``alive/station``
``sim``        ``sim/clock``, ``sim/truth``, ``sim/collision``, ``sim/robot/*/{sensors,scan}``,
               ``drone/*/frame`` (its drone's camera); presence ``alive/sim``
``drone``      ``drone/*/frame`` (a drone companion computer)
robot ``<id>`` ``robot/<id>/state``, ``robot/<id>/scan``, ``robot/<id>/info``, ``sim/robot/<id>/cmd_vel``; presence
               ``alive/agent/<id>``
``observer``   nothing (tests, tools, recorders: they only subscribe)
=============  ==============================================================================

Every identity may subscribe to anything of the fleet and send anything out; the rest is
denied.  A certificate of the fleet's CA with another name can open a link and do nothing.
"""
from __future__ import annotations

STATION, SIM, DRONE, OBSERVER = "station", "sim", "drone", "observer"
SERVICES = (STATION, SIM, DRONE, OBSERVER)

_ALL_MESSAGES = ["put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
                 "liveliness_token", "declare_liveliness_subscriber", "liveliness_query"]
_READ = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query", "query"]


def publishes(root: str, identity: str) -> tuple[list[str], list[str]]:
    """(keys ``identity`` may put, liveliness tokens it may declare), for a fleet's ``root``."""
    if identity == STATION:
        return ([f"{root}/robot/*/cmd", f"{root}/robot/*/rejoin", f"{root}/robot/*/camera_fix", f"{root}/robot/*/slam_fix",
                 f"{root}/group/cmd", f"{root}/station/heartbeat"], [f"{root}/alive/station"])
    if identity == SIM:
        return ([f"{root}/sim/clock", f"{root}/sim/truth", f"{root}/sim/collision",
                 *(f"{root}/sim/robot/*/{s}" for s in ("sensors", "scan")), f"{root}/drone/*/frame"],
                [f"{root}/alive/sim"])
    if identity == DRONE:
        return [f"{root}/drone/*/frame"], []
    if identity == OBSERVER:
        return [], []
    return ([f"{root}/robot/{identity}/state", f"{root}/robot/{identity}/scan", f"{root}/robot/{identity}/info",
             f"{root}/sim/robot/{identity}/cmd_vel"],
            [f"{root}/alive/agent/{identity}"])


def fleet_access_control(root: str, robots: tuple[str, ...], names: dict[str, str] | None = None) -> dict:
    """The ``access_control`` section of a Zenoh config for the fleet under ``root``
    (``fleet/<f>``) with these robot ids; ``names`` maps an identity to its certificate's common
    name where the two differ (a deployed fleet's generations, ``r2@3``)."""
    identities = [*SERVICES, *robots]
    names = names or {}
    common = {i: names.get(i, i) for i in identities}
    rules = [
        {"id": "send", "messages": _ALL_MESSAGES, "flows": ["egress"], "permission": "allow", "key_exprs": [f"{root}/**"]},
        {"id": "read", "messages": _READ, "flows": ["ingress"], "permission": "allow", "key_exprs": [f"{root}/**"]},
        # the answers to a liveliness query (presence with history) are replies from anyone
        {"id": "presence_replies", "messages": ["reply"], "flows": ["ingress"], "permission": "allow",
         "key_exprs": [f"{root}/alive/**"]},
    ]
    subjects = [{"id": "member", "cert_common_names": [common[i] for i in identities]}]
    policies = [{"rules": ["send", "read", "presence_replies"], "subjects": ["member"]}]
    for k, identity in enumerate(identities):
        puts, tokens = publishes(root, identity)
        subject = f"id{k}"
        subjects.append({"id": subject, "cert_common_names": [common[identity]]})
        names = []
        if puts:
            rules.append({"id": f"put{k}", "messages": ["put"], "flows": ["ingress"], "permission": "allow", "key_exprs": puts})
            names.append(f"put{k}")
        if tokens:
            rules.append({"id": f"token{k}", "messages": ["liveliness_token"], "flows": ["ingress"], "permission": "allow",
                          "key_exprs": tokens})
            names.append(f"token{k}")
        if names:
            policies.append({"rules": names, "subjects": [subject]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}
