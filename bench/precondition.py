"""A benchmark that cannot measure what it is for says why: its row fails and `bench.run` exits 1."""


class PreconditionFailed(RuntimeError):
    """What a benchmark needed and did not get (robots not online, a map that does not grow, data missing)."""
