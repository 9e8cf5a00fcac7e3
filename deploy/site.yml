# fleetd's deploy: the station first (it is the bus's router), then every board in parallel.
# Run by `fleetd deploy INVENTORY` (docs/deploy.md), or by hand on the inventory it prepared:
#   ANSIBLE_CONFIG=deploy/ansible.cfg ansible-playbook -i STATE/inventory.yml deploy/site.yml
# Each machine: the fleetd user, the wheelhouse, a venv for the version, the release (config),
# the bus credentials, the unit; the service restarted only when one of them changed; then the
# health check on the bus, and a roll-back to the previous release when it fails.

- name: fleetd station
  hosts: fleet_station
  any_errors_fatal: true          # no board is touched while the station is not up
  tasks:
    - ansible.builtin.include_tasks: tasks/machine.yml
    - ansible.builtin.include_tasks: tasks/health.yml

- name: fleetd agents
  hosts: fleet_boards
  tasks:
    - ansible.builtin.include_tasks: tasks/machine.yml
    - ansible.builtin.include_tasks: tasks/health.yml
