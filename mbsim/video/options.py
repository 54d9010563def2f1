"""The video options of the command line: ``mbsim run NAME --video PATH`` and ``mbsim render``.

``mbsim run NAME --video out/NAME.mp4`` records the scenario's run (:func:`capture`),
saves the recording to ``OUT/NAME_video.parquet`` and renders it;
``mbsim render OUT/NAME_video.parquet --video PATH`` renders a saved recording
again, with other settings, without re-running.

Texts (``--video-text SERIES``, repeatable) print a series of the scenario's
saved table on every frame: an MRP (a series named ``sigma_*``, the monogram
convention of :mod:`mbsim.notation`) as its principal angle in deg, another vector
as its norm, a scalar as it is.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mbsim.errors import ConfigurationError
from mbsim.video.capture import Captured, capture
from mbsim.video.frames import CAMERAS
from mbsim.video.output import render_video
from mbsim.video.recording import Recording

__all__ = ["add_run_arguments", "add_render_arguments", "capture_for", "write_video",
           "render_main", "display_value"]


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT, e.g. 640x480, got {text!r}") from None
    return width, height


def _rendering_arguments(group: Any) -> None:
    group.add_argument("--video-seconds", type=float, default=None, metavar="S",
                       help="video length (default: the simulated span, clipped to 1-10 s)")
    group.add_argument("--video-fps", type=float, default=30.0, metavar="FPS",
                       help="frames per second (default 30)")
    group.add_argument("--video-size", type=_size, default=(640, 480), metavar="WxH",
                       help="frame size in pixels (default 640x480)")
    group.add_argument("--video-camera", choices=CAMERAS, default="follow",
                       help="follow the hub (default) or stay fixed in the inertial frame")


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``mbsim run NAME`` that make a video of the run."""
    group = parser.add_argument_group("video (pip install \"mbsim[video]\" for MP4)")
    group.add_argument("--video", type=Path, default=None, metavar="PATH",
                       help="render a video of the run to PATH (.mp4 or .gif) and a poster "
                            "beside it (STEM_poster.png); save OUT/NAME_video.parquet")
    _rendering_arguments(group)
    group.add_argument("--video-text", action="append", default=[], metavar="SERIES",
                       help="print a saved series on every frame (repeatable; sigma_* as "
                            "an angle in deg, vectors as their norm)")
    group.add_argument("--earth-at", type=float, nargs=3, default=None, metavar=("X", "Y", "Z"),
                       help="the Earth's position in N (m), for an arrow towards it "
                            "(0 0 0 in an Earth-centred scenario)")
    group.add_argument("--sun-epoch", type=float, default=None, metavar="JD",
                       help="Julian date (TT) of t = 0, for an arrow towards the Sun "
                            "(mbsim.effects.sun_position; needs --earth-at)")


def add_render_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``mbsim render``."""
    parser.add_argument("recording", type=Path,
                        help="a saved recording (OUT/NAME_video.parquet of mbsim run NAME "
                             "--video)")
    parser.add_argument("--video", type=Path, required=True, metavar="PATH",
                        help="the video to write (.mp4 or .gif), and STEM_poster.png beside it")
    parser.add_argument("--vehicle", type=Path, default=None,
                        help="the vehicle file (default: the one the recording names)")
    _rendering_arguments(parser)


def capture_for(args: argparse.Namespace) -> contextlib.AbstractContextManager[Captured | None]:
    """A :func:`capture` of the run when ``--video`` was given, else a block that does nothing."""
    if args.video is None:
        return contextlib.nullcontext(None)
    earth = None if args.earth_at is None else np.array(args.earth_at, dtype=float)
    sun: Any = None
    if args.sun_epoch is not None:
        if earth is None:
            raise ConfigurationError("--sun-epoch places the Sun relative to the Earth: give "
                                     "--earth-at X Y Z too")
        from mbsim.effects.ephemeris import SECONDS_PER_DAY, sun_position

        epoch, r_E = float(args.sun_epoch), earth

        def sun(t: float) -> np.ndarray:  # r_SunN_N (m) at simulation time t (s)
            return r_E + sun_position(epoch + t / SECONDS_PER_DAY)

    return capture(earth=earth, sun=sun)


def display_value(name: str, values: np.ndarray, unit: str) -> tuple[np.ndarray, str]:
    """A series as the one number per time a frame prints, and its unit (see the module)."""
    values = np.asarray(values, dtype=float)
    flat = values.reshape(len(values), -1)
    if name.startswith("sigma_") and flat.shape[1] == 3:
        return np.degrees(4.0 * np.arctan(np.linalg.norm(flat, axis=1))), "deg"
    if flat.shape[1] == 1:
        return flat[:, 0], unit
    return np.linalg.norm(flat, axis=1), unit


def write_video(captured: Captured, args: argparse.Namespace, series: Mapping[str, Any],
                units: Mapping[str, str], name: str, out: Path) -> list[Path]:
    """Save the captured recording (``OUT/NAME_video.parquet``) and render it; the paths."""
    recording = captured.recording()
    ran = sum(r.samples() > 1 for r in captured.recorders)
    if ran > 1:
        print(f"mbsim: the video shows the first of the {ran} simulations {name} ran",
              file=sys.stderr)
    for text in args.video_text:
        if text not in series or text == "t":
            saved = ", ".join(k for k in series if k != "t")
            raise ConfigurationError(f"--video-text {text}: the scenario saves no series "
                                     f"{text!r}; it saves {saved}")
        values, unit = display_value(text, series[text], units.get(text, ""))
        recording.add_text(text, values, unit, t=np.asarray(series["t"], dtype=float))
    composed = captured.recorder.scene.vehicle.composed_mjcf
    if composed:  # several files in one scene: the composed vehicle, for mbsim render
        vehicle = out / f"{name}_vehicle.xml"
        vehicle.write_text(composed)
        recording = dataclasses.replace(recording, vehicle=str(vehicle.resolve()))
    data = recording.to_parquet(out / f"{name}_video.parquet")
    # The run's own compiled model: also a vehicle composed of several files.
    return [data, *_render(recording, args, captured.recorder.scene.vehicle.mj_model)]


def _render(recording: Recording, args: argparse.Namespace, model: Any = None) -> list[Path]:
    width, height = args.video_size
    return render_video(recording, args.video, duration=args.video_seconds, fps=args.video_fps,
                        width=width, height=height, camera=args.video_camera, model=model)


def render_main(args: argparse.Namespace) -> int:
    """``mbsim render``: a saved recording to a video and its poster."""
    recording = Recording.from_parquet(args.recording, vehicle=args.vehicle)
    for path in _render(recording, args):
        print(f"video: {path}")
    return 0
