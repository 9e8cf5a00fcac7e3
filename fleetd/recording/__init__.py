"""Recording and replay: every mission in an MCAP file (docs/recording.md).

* `bus_topics`: which bus messages are recorded, as their own key expression and wire bytes;
* `fleetd.station.input_tape`: the station's inputs, each call with its fleet-clock time, so a fresh `Station` can
  be fed the same run (`replay`);
* `foxglove_view`: the same things in Foxglove's schemas (its 3D panel opens a file as is);
* `mcap_sink`: the file itself, written off the control loop, chunked, zstd, crash-safe;
* `station_recorder`: what a station runtime (on the bus, or in-process) hands the sink;
* `reading`, `replay`: reading files back (info, export, repair) and replaying them.
"""
LAYER = "runtime"
