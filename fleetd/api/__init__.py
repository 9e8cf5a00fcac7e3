"""The REST + WebSocket API under /api/v1 (adapter layer, FastAPI); OpenAPI at /docs.

Belongs here: routes, the API's own request and response models (`schemas`) and the views
that build them from the station's state.  Not here: decisions (the station answers a
command or refuses it; the API maps the refusal to a status code).
"""

LAYER = "adapter"
