"""Ground truth from a 2-D LiDAR and retro-reflective landmarks (thesis §6, and better).

``reflectors`` finds the landmarks in scans; ``thesis_method`` is the published step-by-step
method; ``association``, ``landmark_solver`` and ``scan_localizer`` localize every scan against a
landmark map (``landmark_map``: files and on-the-fly mapping) by weighted least squares;
``range_offset`` calibrates the scanner's common range offset; ``map_check`` tells a wrong map.
"""
