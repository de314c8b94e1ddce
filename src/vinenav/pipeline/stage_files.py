"""Names of the files experiment stages leave in their cache folders, read by the report, and of
the report folder's result file."""

FILTERED = "filtered.tum"
"""A filter stage's published poses (TUM)."""
REFERENCE = "reference.tum"
"""A LiDAR ground-truth stage's trajectory (TUM)."""
VO_FRAMES = "vo_frames.csv"
"""The visual odometry stage's per-frame statistics."""
FILTER_COUNTS = "counts.json"
"""A filter stage's per-sensor counts, innovations and warnings."""
SUMMARY_FILE = "summary.json"
"""The experiment's result (:class:`vinenav.evaluation.result.ExperimentResult`) in its report."""
