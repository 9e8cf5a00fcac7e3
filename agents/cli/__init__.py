"""Command-line entry points of the board (runtime layer): ``fleet-agent`` (`main`)."""
LAYER = "runtime"
