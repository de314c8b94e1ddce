"""Static frame transforms for the localizer: a small tree of ``T_parent_child`` and look-ups.

``lookup(target, source)`` returns ``T_target_source`` (rotation ``R`` (3, 3) and translation
``t`` (3,), metres) taking coordinates in ``source`` to ``target``, composed along the tree of the
given static transforms (both directions). Unknown pairs are reported by the caller.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from vinenav.fusion.model import Array
from vinenav.geometry import rotation_from_quat
from vinenav.types import StaticTransform


@dataclass(frozen=True, eq=False)
class Rigid:
    """A rigid transform ``T_a_b``: ``p_a = R p_b + t``."""

    R: Array
    t: Array

    @staticmethod
    def identity() -> Rigid:
        """The identity transform."""
        return Rigid(np.eye(3), np.zeros(3))

    def inverse(self) -> Rigid:
        """``T_b_a``."""
        return Rigid(self.R.T, -(self.R.T @ self.t))

    def compose(self, other: Rigid) -> Rigid:
        """``T_a_b * T_b_c = T_a_c``."""
        return Rigid(self.R @ other.R, self.R @ other.t + self.t)

    @property
    def is_identity(self) -> bool:
        """True when rotation and translation are the identity within 1e-12."""
        return bool(
            np.allclose(self.R, np.eye(3), atol=1e-12) and np.allclose(self.t, 0, atol=1e-12)
        )


def _read_only(a: Array) -> Array:
    a.setflags(write=False)
    return a


IDENTITY = Rigid(_read_only(np.eye(3)), _read_only(np.zeros(3)))
"""A shared identity transform (read-only arrays: look-ups return it without allocating)."""


def rigid_from_static(tf: StaticTransform) -> Rigid:
    """``T_parent_child`` of a :class:`~vinenav.types.StaticTransform`."""
    return Rigid(
        rotation_from_quat(np.asarray(tf.quat_xyzw, dtype=np.float64)),
        np.asarray(tf.translation_xyz, dtype=np.float64).reshape(3).copy(),
    )


class TransformTree:
    """Static transforms between named frames, looked up along any chain of them."""

    def __init__(self, transforms: Iterable[StaticTransform] = ()) -> None:
        self._edges: dict[str, dict[str, Rigid]] = {}
        self._cache: dict[tuple[str, str], Rigid | None] = {}
        for tf in transforms:
            self.add(tf)

    def add(self, tf: StaticTransform) -> None:
        """Add (or replace) ``T_parent_child``."""
        T = rigid_from_static(tf)
        self._edges.setdefault(tf.parent_frame, {})[tf.child_frame] = T
        self._edges.setdefault(tf.child_frame, {})[tf.parent_frame] = T.inverse()
        self._cache.clear()

    @property
    def frames(self) -> list[str]:
        """Every frame named by a transform, sorted."""
        return sorted(self._edges)

    def lookup(self, target: str, source: str) -> Rigid | None:
        """``T_target_source``; identity when the frames are equal or ``source`` is empty;
        ``None`` when no chain of transforms connects them."""
        if not source or source == target:
            return IDENTITY
        key = (target, source)
        if key not in self._cache:
            self._cache[key] = self._search(target, source)
        return self._cache[key]

    def _search(self, target: str, source: str) -> Rigid | None:
        # Breadth-first from target; T accumulates T_target_frame.
        seen = {target: Rigid.identity()}
        todo = deque([target])
        while todo:
            frame = todo.popleft()
            for nxt, T_frame_nxt in self._edges.get(frame, {}).items():
                if nxt in seen:
                    continue
                seen[nxt] = seen[frame].compose(T_frame_nxt)
                if nxt == source:
                    return seen[nxt]
                todo.append(nxt)
        return None
