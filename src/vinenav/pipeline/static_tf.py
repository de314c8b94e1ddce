"""Fixed transforms in the words users know: ``PARENT CHILD X Y Z YAW PITCH ROLL``.

The order is ``static_transform_publisher``'s (``x y z yaw pitch roll frame_id child_frame_id``)
with the frames first: translation in metres, angles in radians, rotation ``Rz(yaw) Ry(pitch)
Rx(roll)``; it gives ``T_parent_child``. ``--static-tf`` on the command line and
``static_transforms`` in a robot description use the same words.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vinenav.errors import InputError
from vinenav.geometry import quat_from_rpy
from vinenav.recording import normalise_frame
from vinenav.types import StaticTransform

STATIC_TF_FLAG = "--static-tf"
TransformWords = tuple[str, str, float, float, float, float, float, float]
"""``(parent, child, x, y, z, yaw, pitch, roll)``, metres and radians."""


def transform_from_words(words: TransformWords) -> StaticTransform:
    """``T_parent_child`` of one transform in words (frames normalised)."""
    parent, child, x, y, z, yaw, pitch, roll = words
    return StaticTransform(
        normalise_frame(parent),
        normalise_frame(child),
        np.array([x, y, z], dtype=np.float64),
        quat_from_rpy(roll, pitch, yaw),
    )


def split_static_tf_words(words: Sequence[str]) -> tuple[list[str], list[TransformWords]]:
    """Split command-line words into the other words and the ``--static-tf`` groups.

    Raises:
        InputError: a ``--static-tf`` with fewer than 8 words or non-numeric values.
    """
    rest: list[str] = []
    groups: list[TransformWords] = []
    i = 0
    while i < len(words):
        if words[i] != STATIC_TF_FLAG:
            rest.append(words[i])
            i += 1
            continue
        spec = list(words[i + 1 : i + 9])
        if len(spec) != 8:
            raise InputError(
                f"{STATIC_TF_FLAG} needs PARENT CHILD X Y Z YAW PITCH ROLL, got {' '.join(spec)!r}",
                field=STATIC_TF_FLAG,
            )
        try:
            x, y, z, yaw, pitch, roll = (float(v) for v in spec[2:])
        except ValueError:
            raise InputError(
                f"{STATIC_TF_FLAG} {' '.join(spec)}: X Y Z YAW PITCH ROLL must be numbers",
                field=STATIC_TF_FLAG,
            ) from None
        groups.append((spec[0], spec[1], x, y, z, yaw, pitch, roll))
        i += 9
    return rest, groups


def static_transforms_from_words(words: Sequence[str]) -> tuple[list[Path], list[StaticTransform]]:
    """Bag paths and ``--static-tf`` transforms of ``vinenav fuse``'s words.

    Raises:
        InputError: as :func:`split_static_tf_words`.
    """
    rest, groups = split_static_tf_words(words)
    return [Path(w) for w in rest], [transform_from_words(g) for g in groups]
