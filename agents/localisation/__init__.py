"""Localisation (algorithm layer): fusing wheel odometry, GPS and the drone camera into one pose
estimate (S11).

Belongs here: estimators fed values in time order.  Not here: reading the sensors (the
drivers) or their messages (the agent component maps them).
"""

LAYER = "algorithm"
