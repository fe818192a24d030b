"""Writing the frames of an episode as a film, for every task kind that renders one (`mlrl
render`): a GIF through Pillow, an MP4 ('mp4v') through OpenCV, or a PNG of the last frame."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

FORMATS = (".gif", ".mp4", ".png")
"""The extensions `write_animation` writes."""


def write_animation(frames: list[np.ndarray], out: Path, fps: float) -> None:
    """GIF through Pillow or MP4 ('mp4v') through cv2.VideoWriter, by the file's extension."""
    out = Path(out)
    ext = out.suffix.lower()
    if ext == ".gif":
        from PIL import Image
        # one palette for the whole film: no flicker between frames, and quantising is quick
        palette = Image.fromarray(frames[len(frames) // 2]).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
        images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
        images[0].save(out, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    elif ext == ".mp4":
        h, w = frames[0].shape[:2]
        writer = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
        if not writer.isOpened():
            raise OSError(f"{out}: OpenCV cannot write an MP4 here")
        for f in frames:
            writer.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
        writer.release()
    elif ext == ".png":
        cv2.imwrite(str(out), cv2.cvtColor(frames[-1], cv2.COLOR_RGB2BGR))
    else:
        raise ValueError(f"{out}: unknown extension {ext!r} (use .gif, .mp4 or .png for one frame)")
