"""An animated GIF writer through Pillow (a matplotlib dependency), for those without ffmpeg."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

__all__ = ["write_gif"]


def write_gif(frames, path, fps: float = 25.0) -> Path:
    """Write K (H, W, 3) uint8 frames to `path` as a looping GIF at `fps` frames per second."""
    frames = [np.asarray(frame) for frame in frames]
    if not frames:
        raise ValueError("write_gif needs at least one frame")
    if any(frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3 for frame in frames):
        raise ValueError("frames must be (H, W, 3) uint8 arrays")
    if not fps > 0:
        raise ValueError(f"fps must be in (0, inf), got {fps!r}")
    path = Path(path)
    # GIF stores durations in hundredths of a second; Pillow takes milliseconds.
    duration = max(20, int(round(1000.0 / fps / 10.0)) * 10)
    images = [Image.fromarray(frame).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
              for frame in frames]
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=duration, loop=0, optimize=False, disposal=1)
    return path
