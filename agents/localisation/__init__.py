"""Localisation: fusing wheel odometry, GPS and the drone camera into one pose estimate (S11)."""

LAYER = "algorithm"
