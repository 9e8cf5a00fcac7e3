"""The deploy (runtime layer): fleetd onto the robot boards and the station's machine over SSH,
with Ansible (``deploy/`` holds the playbooks; docs/deploy.md).

`inventory` reads the fleet's inventory; `build` makes the wheel and the wheelhouses;
`credentials` keeps the bus's CA and the members' certificate generations (rotate, revoke);
`prepare` renders each machine's config and units (`units`) and the Ansible inventory;
`health` is the check on the bus after a machine is deployed; `runner` runs the playbooks and
reads their report.

Belongs here: what the deploying machine does.  Not here: what runs on a board during a
deploy (``deploy/files/fleetd-board``, standard library only), the agent itself.
"""
LAYER = "runtime"
