# `fleetd deploy INVENTORY --rollback`: every machine back to the release it ran before the
# last deploy (its version and its config), restarted and health-checked.
- name: fleetd station back to its previous release
  hosts: fleet_station
  tasks:
    - ansible.builtin.include_tasks: tasks/rollback.yml

- name: fleetd agents back to their previous release
  hosts: fleet_boards
  tasks:
    - ansible.builtin.include_tasks: tasks/rollback.yml
