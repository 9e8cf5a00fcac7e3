# Is the machine up and on the bus with the version just installed?  Else back to the release
# it ran before (when there was one), restarted, and the machine reported as failed.
- name: health check
  block:
    - name: "health: on the bus within {{ fleetd_health_timeout_s }} s"
      ansible.builtin.command:
        argv: "{{ [fleetd_controller_python, '-m', 'fleetd.deploy.health', '--bus', fleetd_probe_config,
                   '--timeout', fleetd_health_timeout_s | string]
                  + (['--station'] if fleetd_robot_id is not defined
                     else ['--robot', fleetd_robot_id, '--version', fleetd_version]) }}"
      delegate_to: localhost
      become: false
      vars:
        ansible_python_interpreter: "{{ fleetd_controller_python }}"
      changed_when: false
      register: fleetd_health
  rescue:
    - name: back to the previous release (the failed one deleted)
      ansible.builtin.command:
        argv: [/opt/fleetd/bin/fleetd-board, rollback, --discard]
      when: fleetd_activate.changed
      register: fleetd_rollback
      changed_when: (fleetd_rollback.stdout | from_json).changed

    - name: "{{ fleetd_unit }} restarted on the previous release"
      ansible.builtin.command:
        argv: [/opt/fleetd/bin/fleetd-board, service, restart, "{{ fleetd_unit }}", --manager, "{{ fleetd_service_manager }}"]
      when: fleetd_rollback is changed

    - name: the deploy failed here
      ansible.builtin.fail:
        msg: >-
          {{ fleetd_health.stderr | default('the health check failed') }};
          {{ ('rolled back to ' ~ (fleetd_rollback.stdout | from_json).version)
             if fleetd_rollback is changed else 'nothing to roll back to' }}
