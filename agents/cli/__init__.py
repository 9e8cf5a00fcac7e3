"""Command-line entry point of the board (runtime layer): ``fleet-agent`` (`main`).  Argument
parsing, config loading and signals only; the loop is `agents.runtime.agent_runtime`.
"""
LAYER = "runtime"
