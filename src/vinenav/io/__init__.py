"""File formats: trajectories, bags. Formats only, no algorithms."""
