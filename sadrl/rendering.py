"""Rendering helpers shared by the environments: frames to an animated GIF."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sadrl.errors import InvalidParameterError, OutputError

__all__ = ["check_gif_path", "save_gif"]


def check_gif_path(path: str | Path) -> Path:
    """Raise :class:`OutputError` unless ``path`` names a ``.gif`` in a writable folder
    (checked before an episode is played, so nothing is computed for nothing)."""
    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise OutputError(f"--gif needs a file name ending in .gif, got {str(path)!r}")
    if path.is_dir():
        raise OutputError(f"{path} is a folder, not a GIF file name")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise OutputError(f"cannot write {path}: {parent} is not a writable folder")
    return path


def save_gif(frames: Sequence[np.ndarray], path: str | Path, fps: float = 4) -> Path:
    """Write ``rgb_array`` frames as an animated GIF (needs Pillow) and return its path."""
    from PIL import Image

    if len(frames) == 0:
        raise InvalidParameterError("save_gif needs at least one frame")
    if not fps > 0:
        raise InvalidParameterError(f"fps must be positive, got {fps}")
    images = [Image.fromarray(np.asarray(frame, dtype=np.uint8)) for frame in frames]
    path = check_gif_path(path)
    images[0].save(
        path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0
    )
    return path
