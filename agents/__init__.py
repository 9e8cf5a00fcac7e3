"""The robot-board side of fleetd: the agent, and the light base the whole system shares.

`agents` is the only package a robot board installs (``pip install fleetd[agent]``:
zenoh, numpy, pydantic).  The station (`fleetd`) and the simulator (`sim_backends`)
import its wire contract (`agents.wire`), bus (`agents.transport.bus`) and config loading
(`agents.config.loading`); it never imports them.
"""
