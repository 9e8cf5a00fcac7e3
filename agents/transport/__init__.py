"""Transport (adapter layer): the Zenoh bus (`bus`: sessions from config, typed publish and
subscribe, presence by liveliness) and the count of what it drops (`drops`).

Belongs here: everything that touches Zenoh.  Not here: message types (`agents.wire`), what
a process does with the messages (its runtime).
"""
LAYER = "adapter"
