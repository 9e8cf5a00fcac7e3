# One machine's release: idempotent, every step says whether it changed anything.
- name: the fleetd group
  ansible.builtin.group:
    name: fleetd
    system: true

- name: the fleetd user (no login, no home; dialout for the serial devices)
  ansible.builtin.user:
    name: fleetd
    group: fleetd
    groups: ["dialout"]
    append: true
    system: true
    shell: /usr/sbin/nologin
    create_home: false
    home: /var/lib/fleetd

- name: /opt/fleetd/bin
  ansible.builtin.file:
    path: /opt/fleetd/bin
    state: directory
    mode: "0755"

- name: fleetd-board (releases and services on the machine)
  ansible.builtin.copy:
    src: files/fleetd-board
    dest: /opt/fleetd/bin/fleetd-board
    mode: "0755"

- name: directories
  ansible.builtin.command:
    argv: [/opt/fleetd/bin/fleetd-board, layout, "{{ fleetd_release }}", --wheelhouse, "{{ fleetd_wheelhouse_name }}"]
  register: fleetd_layout
  changed_when: (fleetd_layout.stdout | from_json).changed

- name: the wheelhouse (every wheel the venv needs, one tar; the machine needs no index)
  ansible.builtin.copy:
    src: "{{ fleetd_wheelhouse }}"
    dest: "/opt/fleetd/wheelhouse/{{ fleetd_wheelhouse_name }}.tar"
    mode: "0644"

- name: "fleetd {{ fleetd_version }} in its venv"
  ansible.builtin.command:
    argv: [/opt/fleetd/bin/fleetd-board, install, "{{ fleetd_version }}", --wheelhouse,
           "/opt/fleetd/wheelhouse/{{ fleetd_wheelhouse_name }}.tar",
           --extra, "{{ fleetd_extra }}", --python, "{{ ansible_python_interpreter }}"]
  register: fleetd_install
  changed_when: (fleetd_install.stdout | from_json).changed

- name: the release's config
  ansible.builtin.copy:
    src: "{{ fleetd_files }}/{{ fleetd_config_name }}"
    dest: "/opt/fleetd/releases/{{ fleetd_release }}/{{ fleetd_config_name }}"
    owner: root
    group: fleetd
    mode: "0640"

- name: the bus credentials (the CA, this machine's certificate and key)
  ansible.builtin.copy:
    src: "{{ item.src }}"
    dest: "/etc/fleetd/bus/{{ item.dest }}"
    owner: root
    group: fleetd
    mode: "{{ item.mode }}"
  loop:
    - { src: "{{ fleetd_bus_ca }}", dest: ca.pem, mode: "0644" }
    - { src: "{{ fleetd_bus_certificate }}", dest: "{{ fleetd_identity }}.pem", mode: "0644" }
    - { src: "{{ fleetd_bus_key }}", dest: "{{ fleetd_identity }}.key", mode: "0640" }
  loop_control:
    label: "{{ item.dest }}"
  register: fleetd_credentials

- name: "the {{ fleetd_unit }} unit"
  ansible.builtin.copy:
    src: "{{ fleetd_files }}/{{ fleetd_unit }}.service"
    dest: "/etc/systemd/system/{{ fleetd_unit }}.service"
    mode: "0644"
  register: fleetd_unit_file

- name: the release made current
  ansible.builtin.command:
    argv: [/opt/fleetd/bin/fleetd-board, activate, "{{ fleetd_release }}", --version, "{{ fleetd_version }}",
           --config, "{{ fleetd_config_name }}"]
  register: fleetd_activate
  changed_when: (fleetd_activate.stdout | from_json).changed

- name: "{{ fleetd_unit }} restarted on the new release"
  ansible.builtin.command:
    argv: [/opt/fleetd/bin/fleetd-board, service, restart, "{{ fleetd_unit }}", --manager, "{{ fleetd_service_manager }}"]
  when: fleetd_activate.changed or fleetd_credentials.changed or fleetd_unit_file.changed
  register: fleetd_restart

- name: "{{ fleetd_unit }} running"
  ansible.builtin.command:
    argv: [/opt/fleetd/bin/fleetd-board, service, ensure, "{{ fleetd_unit }}", --manager, "{{ fleetd_service_manager }}"]
  when: fleetd_restart is skipped
  register: fleetd_ensure
  changed_when: (fleetd_ensure.stdout | from_json).changed

- name: old releases pruned
  ansible.builtin.command:
    argv: [/opt/fleetd/bin/fleetd-board, prune, "{{ fleetd_keep_releases + 1 }}", --wheelhouse, "{{ fleetd_wheelhouse_name }}"]
  register: fleetd_prune
  changed_when: (fleetd_prune.stdout | from_json).changed
