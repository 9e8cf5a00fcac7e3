"""The REST + WebSocket API under /api/v1 (FastAPI); OpenAPI at /docs."""

LAYER = "adapter"
