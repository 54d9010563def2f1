"""3-D video of a run, from recorded data, rendered headless by MuJoCo.

Record with :class:`VideoRecorder` (or :func:`capture` around code that runs a
simulation), replay with :func:`render_video` (MP4 or GIF, and a poster PNG) or
frame by frame with :class:`FrameRenderer`. A :class:`Recording` holds the
configuration q in MuJoCo's layout, so runs of either backend render alike, and
saves to Parquet (:meth:`Recording.to_parquet`), from which ``mbsim render``
makes a video without re-running. ``pip install "mbsim[video]"`` brings the MP4
encoder (imageio-ffmpeg); rendering needs EGL or OSMesa (:mod:`mbsim.video.gl`).
"""

from mbsim.video.capture import Captured, capture
from mbsim.video.frames import CAMERAS, FORCE_RGBA, OVERLAYS, FrameRenderer
from mbsim.video.output import default_duration, frame_times, render_video
from mbsim.video.recorder import Position, VideoRecorder
from mbsim.video.recording import Load, Recording, Sample

__all__ = ["CAMERAS", "Captured", "FORCE_RGBA", "FrameRenderer", "Load", "OVERLAYS",
           "Position", "Recording", "Sample", "VideoRecorder", "capture", "default_duration",
           "frame_times", "render_video"]
