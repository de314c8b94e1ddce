"""The TUM RGB-D benchmark folder: ``rgb.txt``, ``depth.txt`` or an association file, and PNGs.

Lists hold ``timestamp filename`` lines (``#`` comments); an association file holds
``rgb_stamp rgb_file depth_stamp depth_file`` per line (the benchmark's ``associate.py`` output).
Without an association file, colour and depth are associated as ``associate.py`` does: pairs
closest in stamp first, each image used once, within ``max_diff_s`` (0.02 s). Depth PNGs are
16-bit, ``value / depth_factor`` metres (5000 for the benchmark), 0 = no data.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError
from vinenav.recording import FRAMES
from vinenav.types import ImageSample

PathLike = str | os.PathLike[str]
TUM_DEPTH_FACTOR = 5000.0
ASSOCIATION_NAMES = ("rgbd_assoc.txt", "associations.txt", "association.txt", "assoc.txt")


@dataclass(frozen=True)
class TumRgbdEntry:
    """One colour image and its associated depth image (``None`` when it has none)."""

    rgb_stamp_s: float
    rgb_path: Path
    depth_stamp_s: float | None
    depth_path: Path | None


def _rows(path: Path, columns: int) -> list[tuple[int, list[str]]]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", path=path) from None
    rows = []
    for number, line in enumerate(text.splitlines(), start=1):
        words = line.split()
        if not words or words[0].startswith("#"):
            continue
        if len(words) < columns:
            raise InputError(
                f"expected {columns} columns, got {len(words)}", path=path, line=number
            )
        try:
            float(words[0])
            if columns == 4:
                float(words[2])
        except ValueError:
            raise InputError("timestamp is not a number", path=path, line=number) from None
        rows.append((number, words))
    return rows


def read_list(path: PathLike) -> list[tuple[float, Path]]:
    """``(stamp_s, file)`` of a ``rgb.txt``/``depth.txt`` list; files relative to its folder."""
    path = Path(path)
    return [(float(w[0]), path.parent / w[1]) for _, w in _rows(path, 2)]


def associate_lists(
    rgb: list[tuple[float, Path]], depth: list[tuple[float, Path]], max_diff_s: float
) -> list[TumRgbdEntry]:
    """Every colour image with its depth image, closest pairs first, each used once."""
    if not rgb:
        return []
    rgb_t = np.array([t for t, _ in rgb])
    depth_t = np.array([t for t, _ in depth]) if depth else np.zeros(0)
    gaps = np.abs(rgb_t[:, None] - depth_t[None, :])
    candidates = np.argwhere(gaps <= max_diff_s)
    order = np.argsort(gaps[candidates[:, 0], candidates[:, 1]], kind="stable")
    partner: dict[int, int] = {}
    used: set[int] = set()
    for i, j in candidates[order]:
        if int(i) not in partner and int(j) not in used:
            partner[int(i)] = int(j)
            used.add(int(j))
    entries = []
    for i, (stamp, file) in enumerate(rgb):
        j = partner.get(i)
        entries.append(
            TumRgbdEntry(stamp, file, None, None)
            if j is None
            else TumRgbdEntry(stamp, file, depth[j][0], depth[j][1])
        )
    return entries


def read_association(path: PathLike) -> list[TumRgbdEntry]:
    """Entries of an association file (``rgb_stamp rgb_file depth_stamp depth_file``)."""
    path = Path(path)
    return [
        TumRgbdEntry(float(w[0]), path.parent / w[1], float(w[2]), path.parent / w[3])
        for _, w in _rows(path, 4)
    ]


def association_file(folder: PathLike, association: PathLike | None = None) -> Path | None:
    """The association file that pairs a folder's frames: ``association`` when given, else the
    first of :data:`ASSOCIATION_NAMES` in the folder; ``None`` when frames are paired by stamp."""
    if association is not None:
        return Path(association)
    folder = Path(folder)
    return next((folder / n for n in ASSOCIATION_NAMES if (folder / n).is_file()), None)


def read_folder(
    folder: PathLike, association: PathLike | None = None, max_diff_s: float = 0.02
) -> list[TumRgbdEntry]:
    """The frames of a TUM RGB-D folder, in colour-stamp order.

    Uses ``association`` when given, else an association file found in the folder, else
    associates ``rgb.txt`` with ``depth.txt`` (a missing ``depth.txt`` leaves every entry without
    depth).

    Raises:
        InputError: no list is found, or a list is malformed.
    """
    folder = Path(folder)
    found = association_file(folder, association)
    if found is not None:
        entries = read_association(found)
    elif (folder / "rgb.txt").is_file():
        depth_list = folder / "depth.txt"
        depth = read_list(depth_list) if depth_list.is_file() else []
        entries = associate_lists(read_list(folder / "rgb.txt"), depth, max_diff_s)
    else:
        raise InputError("not a TUM RGB-D folder: no rgb.txt and no association file", path=folder)
    return sorted(entries, key=lambda e: e.rgb_stamp_s)


def _imread(path: Path, flags: int) -> NDArray[np.generic]:
    image = cv2.imread(str(path), flags)
    if image is None:
        raise InputError("image cannot be read (missing or not an image)", path=path)
    return np.asarray(image)


def read_rgb(entry: TumRgbdEntry) -> ImageSample:
    """The colour image of ``entry`` as an ``rgb8`` :class:`ImageSample`."""
    bgr = _imread(entry.rgb_path, cv2.IMREAD_COLOR)
    return ImageSample(entry.rgb_stamp_s, FRAMES.camera_optical, "rgb8", bgr[:, :, ::-1].copy())


def read_depth(entry: TumRgbdEntry, depth_factor: float = TUM_DEPTH_FACTOR) -> ImageSample | None:
    """The depth image of ``entry`` as a ``32FC1`` (metres) :class:`ImageSample`, if it has one.

    Raises:
        InputError: the file is not a single-channel 16-bit image.
    """
    if entry.depth_path is None or entry.depth_stamp_s is None:
        return None
    raw = _imread(entry.depth_path, cv2.IMREAD_UNCHANGED)
    if raw.dtype != np.uint16 or raw.ndim != 2:
        raise InputError(
            f"depth must be a 16-bit single-channel PNG, got {raw.dtype} {raw.shape}",
            path=entry.depth_path,
        )
    depth = (raw.astype(np.float32) / np.float32(depth_factor)).astype(np.float32)
    return ImageSample(entry.depth_stamp_s, FRAMES.camera_optical, "32FC1", depth)
