# One machine back to its previous release; a machine with none is left as it is.
- name: back to the previous release
  ansible.builtin.command:
    argv: [/opt/fleetd/bin/fleetd-board, rollback]
  register: fleetd_rollback
  changed_when: (fleetd_rollback.stdout | from_json).changed

- name: "{{ fleetd_unit }} restarted on it"
  ansible.builtin.command:
    argv: [/opt/fleetd/bin/fleetd-board, service, restart, "{{ fleetd_unit }}", --manager, "{{ fleetd_service_manager }}"]
  when: fleetd_rollback is changed

- name: "health: on the bus within {{ fleetd_health_timeout_s }} s"
  ansible.builtin.command:
    argv: "{{ [fleetd_controller_python, '-m', 'fleetd.deploy.health', '--bus', fleetd_probe_config,
               '--timeout', fleetd_health_timeout_s | string]
              + (['--station'] if fleetd_robot_id is not defined
                 else ['--robot', fleetd_robot_id, '--version', (fleetd_rollback.stdout | from_json).version]) }}"
  delegate_to: localhost
  become: false
  vars:
    ansible_python_interpreter: "{{ fleetd_controller_python }}"
  changed_when: false
  when: fleetd_rollback is changed
