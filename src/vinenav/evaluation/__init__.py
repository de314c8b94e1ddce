"""Trajectory evaluation: association, alignment, ATE, RPE, RE and statistics; pure numpy."""
