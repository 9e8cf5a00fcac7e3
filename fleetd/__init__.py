"""fleetd: the ground-station daemon of a drone-guided robot group.

Packages by layer (docs/architecture.md): algorithms `coordinator`, `formation`, `planning`,
`mapping`, `perception`, `drone_guidance`, `slam` (pure, no I/O, no clock); config `config`;
components `station` (the `Station` and its concerns, the map builder); adapters `api`,
`drone` (MAVLink), `frames` (camera frame sources), `datasets` (file readers); runtime
`runtime` (the station's loop, the map service, the drone supervisor) and `cli` (the
``fleetd`` command and its tools).  No module sits here at the top.
"""
