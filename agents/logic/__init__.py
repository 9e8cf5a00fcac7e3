"""The agent's logical level (algorithm layer): the robot's Moore machine of S13
(`automaton`) and the watchdog's rule of when the robot must be held (`watchdog`).

Belongs here: transition tables and pure decision rules, on their own enums.  Not here: the
wire messages (the agent component maps them), clocks (times come in as arguments).
"""
LAYER = "algorithm"
