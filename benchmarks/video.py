"""Video rendering speed: mbsim.video against the bare mujoco.Renderer loop, in one run.

The recording is the branching-panel deployment (``--quick`` legs). Three loops of
``--frames`` frames at ``--size`` (default 900 at 640x480, the issue's target:
<= 20 s on this 2-core machine, encoding included), all on the same model and
recorded states, software EGL (Mesa llvmpipe):

- bare: ``mujoco.Renderer`` (the default free camera, the file's lights),
  ``mj_kinematics``, ``update_scene``, ``render``: MuJoCo's floor;
- frames: :class:`mbsim.video.FrameRenderer.render` (camera framing, key light,
  overlays, text), no encoding;
- mp4: :func:`mbsim.video.render_video` to H.264 (ffmpeg in its own process).

The three loops run in turn ``--repeat`` times (default 3); the table gives each
one's fastest and median wall: the machine's load varies by minutes, and the
fastest is the one least disturbed.

Run: ``python benchmarks/video.py [--frames N] [--size 640x480] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco: the bare Renderer reads it

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from mbsim.scenarios import branching_panels  # noqa: E402
from mbsim.video import FrameRenderer, Recording, capture, render_video  # noqa: E402


def record() -> Recording:
    with capture() as captured:
        branching_panels.run("mujoco", 1500.0)
    return captured.recording()


def bare(recording: Recording, times: np.ndarray, width: int, height: int) -> float:
    model = mujoco.MjModel.from_xml_path(recording.vehicle)
    model.vis.global_.offwidth, model.vis.global_.offheight = width, height
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height, width)
    try:
        start = time.perf_counter()
        for t in times:
            data.qpos[:] = recording.sample(float(t)).q
            mujoco.mj_kinematics(model, data)
            renderer.update_scene(data)
            renderer.render()
        return time.perf_counter() - start
    finally:
        renderer.close()


def frames(recording: Recording, times: np.ndarray, width: int, height: int) -> float:
    with FrameRenderer(recording, width=width, height=height) as renderer:
        start = time.perf_counter()
        for t in times:
            renderer.render(float(t))
        return time.perf_counter() - start


def mp4(recording: Recording, n: int, width: int, height: int) -> float:
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        render_video(recording, Path(folder) / "v.mp4", duration=n / 30.0, fps=30.0,
                     width=width, height=height)
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=900)
    parser.add_argument("--size", default="640x480")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    recording = record()
    times = np.linspace(recording.t[0], recording.t[-1], args.frames)
    loops = {"bare mujoco.Renderer": lambda: bare(recording, times, width, height),
             "mbsim FrameRenderer (overlays, text)":
                 lambda: frames(recording, times, width, height),
             "mbsim render_video -> MP4 (H.264)": lambda: mp4(recording, args.frames, width,
                                                              height)}
    walls: dict[str, list[float]] = {name: [] for name in loops}
    for _ in range(args.repeat):
        for name, loop in loops.items():
            walls[name].append(loop())
    floor = min(walls["bare mujoco.Renderer"])
    print(f"{args.frames} frames at {width}x{height}, {os.cpu_count()} cores, "
          f"MUJOCO_GL={os.environ['MUJOCO_GL']}, {args.repeat} runs each")
    print(f"{'loop':40s} {'min (s)':>8s} {'median':>7s} {'ms/frame':>9s} {'/ bare':>7s}")
    for name, runs in walls.items():
        best = min(runs)
        print(f"{name:40s} {best:8.2f} {np.median(runs):7.2f} {1e3 * best / args.frames:9.1f} "
              f"{best / floor:7.2f}")


if __name__ == "__main__":
    main()
