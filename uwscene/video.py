"""frames/CAMERA/000000.png ... and frames/CAMERA.mp4: a camera's images as PNG files and an
H.264 video (PyAV; opencv-headless only writes mp4v, which browsers and Foxglove do not play).
OpenCV and PyAV are imported when the first frame is written."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from uwscene.errors import OutputError, writing


X264_PRESET = "veryfast"


class FrameWriter:
    """frames/CAMERA/000000.png ... and frames/CAMERA.mp4 (H.264, yuv420p, PyAV) for one camera."""

    def __init__(self, frames_dir: str | Path, camera: str, rate: float):
        self.dir = Path(frames_dir) / camera
        with writing(self.dir):
            self.dir.mkdir(parents=True, exist_ok=True)
        self.mp4 = Path(frames_dir) / f"{camera}.mp4"
        self.rate = rate
        self.count = 0
        self._container = self._stream = None

    def write(self, image: np.ndarray) -> None:
        """image: (h, w, 3) uint8 RGB or (h, w) uint8 grey, top row first."""
        import cv2
        rgb = image if image.ndim == 3 else np.repeat(image[:, :, None], 3, axis=2)
        png = self.dir / f"{self.count:06d}.png"
        # imencode + write, not imwrite: imwrite only returns False, the OS's reason is lost
        ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        if not ok:
            raise OutputError(png, "OpenCV could not encode the frame as PNG")
        with writing(png):
            png.write_bytes(buf)
        with writing(self.mp4):
            self._encode(rgb)
        self.count += 1

    def _encode(self, rgb: np.ndarray) -> None:
        import av
        if self._container is None:
            from fractions import Fraction
            self._container = av.open(str(self.mp4), mode="w")
            self._stream = self._container.add_stream("libx264", rate=Fraction(self.rate).limit_denominator(1000))
            h, w = rgb.shape[:2]
            # yuv420p needs even sizes: pad by one row/column when odd
            self._pad = (h % 2, w % 2)
            self._stream.width, self._stream.height = w + self._pad[1], h + self._pad[0]
            self._stream.pix_fmt = "yuv420p"
            # veryfast: about half medium's (the default) time a frame at 320x240, a smaller file
            # for these noisy frames; one thread, so the bytes do not depend on the core count
            self._stream.options = {"preset": X264_PRESET}
            self._stream.codec_context.thread_count = 1
        if any(self._pad):
            rgb = np.pad(rgb, ((0, self._pad[0]), (0, self._pad[1]), (0, 0)), mode="edge")
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        for packet in self._stream.encode(frame):
            self._container.mux(packet)

    def close(self) -> None:
        if self._container is not None:
            container, self._container = self._container, None
            with writing(self.mp4):
                try:
                    for packet in self._stream.encode():
                        container.mux(packet)
                finally:
                    container.close()
