"""Command-line entry points of the simulator (runtime layer): ``fleet-sim`` (`main`) and the
survey-frames tool (`survey_frames`).  Argument parsing and files only; what they run lives
in `sim_backends.runtime`.
"""
LAYER = "runtime"
