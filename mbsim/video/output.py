"""Video files of a recording: MP4 (H.264, through imageio-ffmpeg) or GIF, and a poster.

A video of ``duration`` seconds at ``fps`` frames per second has
``round(duration * fps)`` frames; frame k shows the recording at
``t_0 + k (t_end - t_0) / (frames - 1)``: the first frame the first recorded time,
the last frame the last, the recorded span spread evenly over the video (real
time when ``duration`` equals the recorded span). The poster is one PNG, a row of
keyframes at evenly spaced frames, the first and the last among them.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from mbsim.errors import ConfigurationError, RenderingUnavailableError
from mbsim.video.frames import OVERLAYS, FrameRenderer
from mbsim.video.recording import Recording

__all__ = ["frame_times", "iter_frames", "render_video", "default_duration", "FORMATS"]

FORMATS = (".mp4", ".gif")
_DEFAULT_MAX_DURATION = 10.0  # s of video when the recorded span is longer


def default_duration(recording: Recording) -> float:
    """The video length (s) used when none is given: the recorded span (real time), at
    most 10 s and at least 1 s."""
    return float(np.clip(recording.duration, 1.0, _DEFAULT_MAX_DURATION))


def frame_times(recording: Recording, duration: float, fps: float) -> np.ndarray:
    """Simulation times (s) of the ``round(duration * fps)`` frames (see the module)."""
    if not (np.isfinite(duration) and duration > 0 and np.isfinite(fps) and fps > 0):
        raise ConfigurationError(f"video: duration ({duration!r} s) and fps ({fps!r}) must "
                                 "be positive")
    n = int(round(duration * fps))
    if n < 1:
        raise ConfigurationError(f"video: {duration} s at {fps} fps is no frame; make it longer")
    return np.linspace(recording.t[0], recording.t[-1], n)


def iter_frames(renderer: FrameRenderer, times: np.ndarray) -> Iterator[np.ndarray]:
    """The frames at ``times`` (s), one (height, width, 3) uint8 array each."""
    for t in times:
        yield renderer.render(float(t))


def render_video(recording: Recording, path: str | Path, *, duration: float | None = None,
                 fps: float = 30.0, width: int = 640, height: int = 480,
                 camera: str = "follow", hub: str | None = None,
                 overlays: Collection[str] = OVERLAYS, poster: str | Path | None = None,
                 keyframes: int = 5, model: Any = None) -> list[Path]:
    """Render ``recording`` to ``path`` (.mp4 or .gif), and a poster PNG; returns the paths.

    Args:
        recording: What to replay.
        path: Output file; its suffix chooses the format (MP4 H.264, or GIF).
        duration: Video length (s); None: :func:`default_duration`.
        fps: Frames per second (GIF stores frame times in 10 ms steps: fps up to 50; its
            frames are kept in memory until written, width x height bytes each).
        width, height: Frame size (pixels); even numbers for MP4 (H.264 4:2:0).
        camera, hub, overlays, model: As for :class:`~mbsim.video.FrameRenderer`.
        poster: The poster PNG; None: ``PATH`` with ``_poster.png`` for its suffix.
        keyframes: Frames in the poster (>= 1).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ConfigurationError(f"video: {path} must end in one of {', '.join(FORMATS)}")
    if suffix == ".mp4" and (width % 2 or height % 2):
        raise ConfigurationError(f"video: H.264 needs an even frame size, got {width} x "
                                 f"{height}")
    if suffix == ".gif" and fps > 50:
        raise ConfigurationError(f"video: a GIF shows at most 50 frames per second, asked {fps}")
    if keyframes < 1:
        raise ConfigurationError(f"video: keyframes must be >= 1, got {keyframes}")
    times = frame_times(recording, default_duration(recording) if duration is None
                        else duration, fps)
    poster = Path(poster) if poster is not None else path.with_name(f"{path.stem}_poster.png")
    picks = set(np.unique(np.linspace(0, len(times) - 1, min(keyframes, len(times)))
                          .round().astype(int)).tolist())
    kept: list[np.ndarray] = []

    def frames() -> Iterator[np.ndarray]:
        for k, frame in enumerate(iter_frames(renderer, times)):
            if k in picks:
                kept.append(frame)
            yield frame

    path.parent.mkdir(parents=True, exist_ok=True)
    with FrameRenderer(recording, width=width, height=height, camera=camera, hub=hub,
                       overlays=overlays, model=model) as renderer:
        if suffix == ".mp4":
            _write_mp4(path, frames(), width, height, fps)
        else:
            _write_gif(path, frames(), fps)
    _write_poster(poster, kept)
    return [path, poster]


def _write_mp4(path: Path, frames: Iterator[np.ndarray], width: int, height: int,
               fps: float) -> None:
    try:
        import imageio_ffmpeg
    except ImportError:
        raise RenderingUnavailableError('MP4 video needs imageio-ffmpeg: pip install '
                                        '"mbsim[video]" (or write a .gif)') from None
    # ffmpeg encodes in its own process, beside the rendering of the next frames.
    writer = imageio_ffmpeg.write_frames(str(path), (width, height), fps=fps, codec="libx264",
                                         pix_fmt_out="yuv420p", macro_block_size=1,
                                         quality=7, ffmpeg_log_level="error",
                                         # half the encoding time of the default preset
                                         # ("medium"), for files 5 % larger
                                         output_params=["-preset", "veryfast"])
    writer.send(None)
    try:
        for frame in frames:
            writer.send(np.ascontiguousarray(frame))
    finally:
        writer.close()


def _write_gif(path: Path, frames: Iterator[np.ndarray], fps: float) -> None:
    from PIL import Image

    # Each frame with its own 256-colour palette: the vehicle's few colours keep.
    images = [Image.fromarray(frame).quantize(colors=256) for frame in frames]
    images[0].save(path, save_all=True, append_images=images[1:], loop=0,
                   duration=round(1000.0 / fps), optimize=True)


def _write_poster(path: Path, frames: list[np.ndarray]) -> None:
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate(frames, axis=1)).save(path)
