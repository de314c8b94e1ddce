"""Where the scanner sits on the robot: the chain of fixed transforms ``base_link → laser``."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from vinenav import geometry
from vinenav.errors import InputError
from vinenav.recording import TF_STATIC_TOPIC
from vinenav.types import StaticTransform

Array = NDArray[np.float64]
MAX_TILT_RAD = math.radians(5.0)
"""A scanner tilted more than this from the base's plane does not scan the robot's plane."""


def scanner_mount(
    transforms: Sequence[StaticTransform], base_frame: str, laser_frame: str
) -> tuple[Array, float]:
    """Planar pose ``x, y, ψ`` (m, m, rad) of ``laser_frame`` in ``base_frame`` and its height
    above the base frame's origin (m), composing the chain of ``transforms`` (``T_parent_child``).

    Raises:
        InputError: no chain links the two frames (the known transforms are listed), or the
            scanner is tilted by more than 5° (or upside down); field ``/tf_static``.
    """
    if laser_frame == base_frame:
        return np.zeros(3), 0.0
    by_child = {t.child_frame: t for t in transforms}
    matrix = np.eye(4)
    frame = laser_frame
    while frame != base_frame:
        link = by_child.pop(frame, None)
        if link is None:
            known = ", ".join(sorted(f"{t.parent_frame}->{t.child_frame}" for t in transforms))
            raise InputError(
                f"no static transform chain from '{base_frame}' to the scanner frame "
                f"'{laser_frame}' (transforms: {known or 'none'})",
                field=TF_STATIC_TOPIC,
            )
        rot = geometry.matrices_from_quats_xyzw(link.quat_xyzw[None, :])[0]
        matrix = geometry.poses_from_parts(link.translation_xyz[None, :], rot[None])[0] @ matrix
        frame = link.parent_frame
    if math.acos(min(1.0, float(matrix[2, 2]))) > MAX_TILT_RAD:
        raise InputError(
            f"the scanner '{laser_frame}' is tilted by more than 5° from '{base_frame}' (or "
            "mounted upside down): its scans are not in the robot's plane",
            field=TF_STATIC_TOPIC,
        )
    planar = np.array([matrix[0, 3], matrix[1, 3], math.atan2(matrix[1, 0], matrix[0, 0])])
    return planar, float(matrix[2, 3])
