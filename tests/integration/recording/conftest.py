"""What recordings are checked against, for the headless and the distributed runs alike."""
from __future__ import annotations

import json
from collections import defaultdict

from fleetd.recording.protobuf_schemas import parse_protobuf
from fleetd.recording.reading import decode, read


def check_recording(path) -> dict[str, int]:
    """Every channel has a schema, every message decodes (Foxglove's against their own schema),
    log times never go back on a channel; returns the message count per topic."""
    rec, messages = read(path)
    counts: dict[str, int] = defaultdict(int)
    last: dict[str, int] = {}
    for ch, m in messages:
        schema = rec.schemas.get(ch.schema_id)
        assert schema is not None and schema.data, f"{ch.topic}: no schema"
        if ch.message_encoding == "protobuf":
            assert schema.encoding == "protobuf" and schema.name.startswith("foxglove.")
            parse_protobuf(schema.name, schema.data, m.data)        # raises when it does not fit
        else:
            assert schema.encoding == "jsonschema"
            json.loads(schema.data)
            decode(rec, ch, m.data)                                  # raises when it does not decode
        assert m.log_time >= last.get(ch.topic, 0), f"{ch.topic}: time went back"
        last[ch.topic] = m.log_time
        counts[ch.topic] += 1
    assert rec.torn is None and rec.finished, rec.torn
    return dict(counts)
