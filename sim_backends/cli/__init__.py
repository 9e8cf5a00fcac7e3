"""Command-line entry points of the simulator (runtime layer): ``fleet-sim`` (`main`) and the
survey-frames tool (`survey_frames`)."""
LAYER = "runtime"
