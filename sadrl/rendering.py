"""Rendering helpers shared by the environments: frames to an animated GIF."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sadrl.errors import InvalidParameterError

__all__ = ["save_gif"]


def save_gif(frames: Sequence[np.ndarray], path: str | Path, fps: float = 4) -> Path:
    """Write ``rgb_array`` frames as an animated GIF (needs Pillow) and return its path."""
    from PIL import Image

    if len(frames) == 0:
        raise InvalidParameterError("save_gif needs at least one frame")
    if not fps > 0:
        raise InvalidParameterError(f"fps must be positive, got {fps}")
    images = [Image.fromarray(np.asarray(frame, dtype=np.uint8)) for frame in frames]
    path = Path(path)
    images[0].save(
        path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0
    )
    return path
