"""Credentials of the fleet (adapter layer): the bus's certificate authority and the
certificates of its members (`bus_credentials`).

Belongs here: making and writing keys and certificates.  Not here: who may publish what
(`agents.transport.access`), the config that points at the files (`agents.config.bus`).
"""
LAYER = "adapter"
