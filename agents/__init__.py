"""The robot-board side of fleetd: the agent, and the light base the whole system shares.

`agents` is the only package a robot board installs (``pip install fleetd[agent]``:
zenoh, numpy, pydantic); the layering test checks it imports nothing else.  The station
(`fleetd`) and the simulator (`sim_backends`) import its wire contract (`agents.wire`), bus
(`agents.transport`) and config loading (`agents.config`); it never imports them.

Packages by layer (docs/architecture.md): algorithms `geometry`, `logic`, `control`,
`localisation`; contract `wire`; config `config`; component `agent`; adapters `transport`,
`drivers`; runtime `runtime`, `cli`.  No module sits here at the top: each lives in the
package of its layer.
"""
