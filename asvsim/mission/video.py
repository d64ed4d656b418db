"""Writing frames to a video file: mp4 through imageio-ffmpeg, gif through Pillow (the "video" extra).

Both are imported only when a video is written. Frames are (height, width, 3) uint8 RGB
arrays, all of one size; the file appears only once complete (written beside the target
under a temporary name, then renamed).
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path
from typing import Self

import numpy as np

from asvsim.core.io import atomic_write_bytes
from asvsim.errors import ConfigError, RenderError

VIDEO_SUFFIXES = (".mp4", ".gif")
_INSTALL = "pip install 'asvsim[video]'"


def video_kind(path: str | Path, key: str = "--out") -> str:
    """"mp4" or "gif" from ``path``'s suffix; anything else is a ConfigError naming ``key``."""
    suffix = Path(path).suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ConfigError(f"{key}: {path} must end in .mp4 or .gif")
    return suffix[1:]


class VideoWriter:
    """Context manager collecting frames into ``path`` (.mp4 or .gif) at ``fps`` frames per second.

    mp4 frames stream to ffmpeg (H.264, yuv420p; width and height must be multiples of 16, so
    no rescaling happens); gif frames are kept in memory and written at the end.
    """

    def __init__(self, path: str | Path, fps: float):
        if not fps > 0:
            raise ConfigError(f"--fps: must be > 0, got {fps}")
        self.path = Path(path)
        self.kind = video_kind(self.path)
        self.fps = float(fps)
        self.frames = 0
        self._gif: list = []
        self._ffmpeg = None
        self._tmp: str | None = None

    def __enter__(self) -> Self:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        return self

    def add(self, frame: np.ndarray) -> None:
        """Append one (h, w, 3) uint8 frame."""
        frame = np.ascontiguousarray(frame, dtype=np.uint8)
        if self.kind == "gif":
            self._gif.append(_pil().fromarray(frame).quantize(colors=256, method=2))  # 2: fast octree
        else:
            if self._ffmpeg is None:
                self._start_mp4(frame.shape[1], frame.shape[0])
            self._ffmpeg.send(frame)
        self.frames += 1

    def _start_mp4(self, width: int, height: int) -> None:
        if width % 16 or height % 16:
            raise ValueError(f"mp4 frames must be multiples of 16 pixels, got {width} x {height}")
        try:
            import imageio_ffmpeg
        except ImportError:
            raise RenderError(f"writing {self.path}: mp4 needs imageio-ffmpeg ({_INSTALL})") from None
        fd, self._tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".mp4", dir=self.path.parent)
        os.close(fd)
        self._ffmpeg = imageio_ffmpeg.write_frames(self._tmp, (width, height), fps=self.fps, codec="libx264",
                                                   macro_block_size=16, ffmpeg_log_level="error")
        self._ffmpeg.send(None)  # start the encoder

    def __exit__(self, exc_type, exc, tb) -> bool:
        if self.kind == "gif":
            if exc_type is None and self._gif:
                buf = io.BytesIO()
                self._gif[0].save(buf, format="GIF", save_all=True, append_images=self._gif[1:],
                                  duration=round(1000.0 / self.fps), loop=0)
                atomic_write_bytes(self.path, buf.getvalue())
            return False
        if self._ffmpeg is not None:
            self._ffmpeg.close()
            if exc_type is None:
                os.chmod(self._tmp, 0o666 & ~_umask())
                os.replace(self._tmp, self.path)
            else:
                Path(self._tmp).unlink(missing_ok=True)
        return False


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _pil():
    try:
        from PIL import Image
    except ImportError:
        raise RenderError(f"gif needs Pillow ({_INSTALL})") from None
    return Image
