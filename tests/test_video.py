"""3-D video from recorded data (mbsim.video): headless, small frames, a few seconds of video.

Pixel tests detect overlays by colour: force arrows are magenta (FORCE_RGBA), a
colour none of the paper's vehicles, nor any other overlay, uses.
"""

from __future__ import annotations

from pathlib import Path

import imageio_ffmpeg
import mujoco
import numpy as np
import pytest
from PIL import Image

from mbsim import Scene, Simulation
from mbsim.cli import main
from mbsim.effects import Thruster, ThrusterOnTimeCmdMsg
from mbsim.errors import ConfigurationError, RenderingUnavailableError
from mbsim.scenarios import SCENARIOS, arm_thrusters, branching_panels
from mbsim.video import FrameRenderer, Load, Recording, VideoRecorder, capture, render_video
from mbsim.video import gl as video_gl

PULSE_PERIOD, PULSE_ON = 2.0, 1.0  # s: each thruster fires 1 s of every 2 s


def magenta_pixels(frame: np.ndarray) -> int:
    r, g, b = (frame[..., k].astype(int) for k in range(3))
    return int(np.count_nonzero((r > 180) & (b > 180) & (g < 70)))


@pytest.fixture(scope="module")
def arm_recordings() -> dict[str, Recording]:
    """The arm-thruster scenario, 4 s, on both backends."""
    out = {}
    for backend in ("mujoco", "pinocchio"):
        with capture() as captured:
            arm_thrusters.run(backend, 4.0)
        out[backend] = captured.recording()
    return out


@pytest.fixture(scope="module")
def pulsed_arm() -> tuple[Recording, list[float]]:
    """The arm-thruster vehicle and controllers, its thrusters fired in 1 s pulses
    (mbsim.effects.Thruster, pulse mode) instead of by the allocation: 12 s."""
    setup = arm_thrusters.build("mujoco")
    sim, scene = setup["sim"], setup["scene"]
    commands = []
    for k in (1, 2):
        thruster = Thruster(max_thrust=3.0, isp=220.0, name=f"pulsed_{k}")
        cmd = ThrusterOnTimeCmdMsg(f"pulse_cmd_{k}")
        thruster.on_time_cmd_in_msg.subscribe_to(cmd)
        scene.add_model_to_dynamics_task(thruster)
        scene.get_single_actuator(f"F_thruster_{k}").actuator_in_msg.subscribe_to(
            thruster.thrust_out_msg)
        commands.append(cmd)
    recorder = VideoRecorder(sim, scene)
    starts = []
    for leg in range(6):
        t = leg * PULSE_PERIOD
        for cmd in commands:
            cmd.write(None, t, on_time=PULSE_ON)
        starts.append(t)
        sim.run(t + PULSE_PERIOD)
    return recorder.recording(), starts


def test_recorded_state_is_the_scenes_and_the_run_is_unchanged():
    """q assembled from frame and joint messages equals the scene's own state; the
    run with a video recorder gives the scenario's saved series bit for bit."""
    setup = arm_thrusters.build("mujoco")
    recorder = VideoRecorder(setup["sim"], setup["scene"])
    setup["sim"].run(4.0)
    bare = arm_thrusters.run("mujoco", 4.0)["series"]
    np.testing.assert_array_equal(setup["recorders"]["hub"].r_BN_N, bare["r_BN_N"])
    np.testing.assert_array_equal(setup["recorders"]["hub"].sigma_BN, bare["sigma_BN"])
    q = setup["scene"].q
    recorded = recorder.recording().q[-1]
    sign = np.sign(q[3] * recorded[3])  # a quaternion and its negative are one attitude
    np.testing.assert_allclose(recorded[3:7] * sign, q[3:7], atol=1e-15)
    np.testing.assert_array_equal(np.delete(recorded, range(3, 7)), np.delete(q, range(3, 7)))


def test_a_ball_joint_is_recorded_from_its_bodies_frames():
    xml = """<mujoco><worldbody><body name="hub" pos="0 0 0"><freejoint/>
      <geom type="box" size="0.5 0.5 0.5" mass="100"/>
      <body name="boom" pos="0.5 0 0" euler="10 20 30"><joint name="shoulder" type="ball"/>
        <geom type="capsule" fromto="0 0 0 1 0 0" size="0.05" mass="2"/></body>
    </body></worldbody></mujoco>"""
    sim = Simulation()
    sim.add_task("dyn", 0.1)
    scene = Scene.from_xml_string(xml)
    sim.add_model_to_task("dyn", scene)
    scene.get_body("hub").set_attitude_rate([0.05, -0.02, 0.1])
    scene._set_v(6, [0.3, -0.2, 0.4], "shoulder rate", 3)  # the ball joint's rate, rad/s
    recorder = VideoRecorder(sim, scene)
    sim.run(2.0)
    rec = recorder.recording()
    assert rec.vehicle == "" and rec.quat_starts == (3, 7)
    q = scene.q
    for s in rec.quat_starts:
        a, b = rec.q[-1, s : s + 4], q[s : s + 4]
        np.testing.assert_allclose(a * np.sign(a @ b), b, atol=1e-12)
    with pytest.raises(ConfigurationError, match="names no vehicle file"):
        FrameRenderer(rec)
    with FrameRenderer(rec, width=64, height=48, model=scene.vehicle.mj_model) as renderer:
        assert renderer.render(1.0).shape == (48, 64, 3)


def test_mp4_and_gif_decode_with_duration_times_fps_frames(arm_recordings, tmp_path):
    rec = arm_recordings["mujoco"]
    mp4, poster = render_video(rec, tmp_path / "arm.mp4", duration=2.0, fps=12,
                               width=96, height=64, keyframes=3)
    reader = imageio_ffmpeg.read_frames(str(mp4))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8).reshape(64, 96, 3) for f in reader]
    assert meta["size"] == (96, 64) and meta["codec"] == "h264"
    assert len(frames) == 24
    assert Image.open(poster).size == (3 * 96, 64)
    gif, _ = render_video(rec, tmp_path / "arm.gif", duration=1.5, fps=10, width=64, height=48)
    assert Image.open(gif).n_frames == 15
    # The first and last frames show the recording's first and last times.
    with FrameRenderer(rec, width=96, height=64) as renderer:
        first = renderer.render(rec.t[0]).astype(int)
    assert np.abs(frames[0].astype(int) - first).mean() < 6  # H.264 at quality 7


def test_thrust_arrows_are_drawn_exactly_when_the_recorded_thrust_is_on(pulsed_arm):
    rec, starts = pulsed_arm
    thrusts = [ld for ld in rec.loads if ld.name.startswith("F_thruster")]
    assert [ld.kind for ld in thrusts] == ["force", "force"]
    times = np.linspace(rec.t[0], rec.t[-1], 60)
    # The recorded thrust (held from the tick at or before t) against the commands.
    held = np.searchsorted(rec.t, times, side="right") - 1
    on = np.array([any(np.any(ld.values[i] != 0) for ld in thrusts) for i in held])
    commanded = np.array([any(s <= t < s + PULSE_ON for s in starts) for t in times])
    assert np.mean(on == commanded) >= 0.95 and 0.3 < on.mean() < 0.7
    with FrameRenderer(rec, width=320, height=240, overlays=["loads"]) as renderer:
        seen = np.array([magenta_pixels(renderer.render(t)) >= 6 for t in times])
    assert np.mean(seen[on]) >= 0.95  # arrows where the thrust is on
    assert np.mean(~seen[~on]) >= 0.95  # none where it is off (the hub torque is not magenta)


def test_deploying_panels_change_the_frames_where_the_panels_are():
    with capture() as captured:
        branching_panels.run("mujoco", 1500.0)  # the --quick legs
    rec = captured.recording()
    angles = rec.q[:, [rec.q_names.index(f"panel_{p}_deploy.q") for p in branching_panels.PANELS]]
    assert np.all(np.abs(angles[0] - angles[-1]) > np.radians(80))  # every panel deployed
    with FrameRenderer(rec, width=160, height=120) as renderer:
        model = renderer.model
        panel_ids = [i for i in range(model.nbody) if model.body(i).name.startswith("panel_")]
        start, end = renderer.render(rec.t[0]), renderer.render(rec.t[-1])
        seg_start = np.isin(renderer.segment(rec.t[0]), panel_ids)
        seg_end = np.isin(renderer.segment(rec.t[-1]), panel_ids)
    union, overlap = seg_start | seg_end, seg_start & seg_end
    assert union.sum() > 0.03 * union.size  # the panels fill a good part of the frame
    assert overlap.sum() < 0.5 * union.sum()  # they moved
    changed = np.abs(start.astype(int) - end.astype(int)).max(axis=2) > 30
    assert changed[union].mean() > 0.5  # where the panels are, the frames differ


def test_a_force_arrow_is_as_long_as_its_scale_says():
    """The largest recorded force is drawn 0.45 vehicle radii long (seen from above,
    the arrow in the image plane: its pixel length is that over the pixel size)."""
    xml = """<mujoco><worldbody><body name="hub"><freejoint/>
      <geom type="sphere" size="0.05" pos="-1 0 0"/><geom type="sphere" size="0.05" pos="1 0 0"/>
    </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    push = Load(name="push", kind="force", world_axes=True, body="hub",
                pos_F_B=np.array([0.0, 0.5, 0.0]), quat_FB=np.array([1.0, 0, 0, 0]),
                values=np.array([[2.0, 0, 0], [2.0, 0, 0]]))
    rec = Recording(t=np.array([0.0, 1.0]), q_names=tuple(f"q{i}" for i in range(7)),
                    q=np.tile([0, 0, 0, 1.0, 0, 0, 0], (2, 1)), quat_starts=(3,), vehicle="",
                    loads=[push])
    with FrameRenderer(rec, width=240, height=240, overlays=["loads"], model=model,
                       azimuth=90.0, elevation=-89.99) as renderer:
        frame = renderer.render(0.5)
        fovy = np.radians(renderer.model.vis.global_.fovy)
        pixel = 2 * renderer.camera.distance * np.tan(fovy / 2) / 240  # m
        expected = 0.45 * renderer.vehicle_radius / pixel
    r, g, b = (frame[..., k].astype(int) for k in range(3))
    cols = np.flatnonzero(((r > 150) & (b > 150) & (g < 90)).any(axis=0))
    assert abs((cols[-1] - cols[0] + 1) - expected) < 0.08 * expected


def test_mujoco_and_pinocchio_runs_render_the_same_frames(arm_recordings):
    """The two backends' states agree to ~1e-10 (m, rad); a pixel here is ~4 cm, so
    rasterisation gives the same pixels but for a boundary passing within that
    distance of a pixel centre: allowed in at most 0.1 % of the pixels."""
    mj, pin = arm_recordings["mujoco"], arm_recordings["pinocchio"]
    np.testing.assert_array_equal(mj.t, pin.t)
    np.testing.assert_allclose(pin.q, mj.q, atol=1e-8)
    frames = {}
    for name, rec in arm_recordings.items():
        rec.add_text("position error", np.linalg.norm(rec.q[:, :3], axis=1), "m")
        with FrameRenderer(rec, width=160, height=120) as renderer:
            frames[name] = np.array([renderer.render(t) for t in np.linspace(0, 4, 5)])
    differ = np.abs(frames["mujoco"].astype(int) - frames["pinocchio"].astype(int)).max(axis=3)
    assert np.mean(differ > 0) <= 1e-3


@pytest.mark.parametrize("name", SCENARIOS)
def test_mbsim_run_video_for_every_packaged_scenario_and_mbsim_render(name, tmp_path, capsys):
    video = tmp_path / f"{name}.mp4"
    args = ["run", name, "--quick", "--out", str(tmp_path), "--video", str(video),
            "--video-seconds", "1", "--video-fps", "4", "--video-size", "64x48"]
    if name == "rw_attitude_control":  # an Earth orbit: N is Earth-centred
        args += ["--earth-at", "0", "0", "0", "--sun-epoch", "2460389.5",
                 "--video-text", "sigma_BR"]
    assert main(args) == 0
    out = capsys.readouterr().out
    saved = tmp_path / f"{name}_video.parquet"
    assert f"video: {saved}" in out and f"video: {video}" in out
    rec = Recording.from_parquet(saved)
    if name == "rw_attitude_control":
        assert set(rec.directions) == {"Earth", "Sun"} and "sigma_BR" in rec.texts
        np.testing.assert_allclose(np.linalg.norm(rec.directions["Earth"], axis=1), 1.0)
        r = rec.q[:, :3]
        np.testing.assert_allclose(rec.directions["Earth"], -r / np.linalg.norm(r, axis=1)[:,
                                   None], atol=1e-12)
    again = tmp_path / "again.gif"
    assert main(["render", str(saved), "--video", str(again), "--video-seconds", "1",
                 "--video-fps", "3", "--video-size", "64x48"]) == 0
    assert Image.open(again).n_frames == 3
    assert len(list(imageio_ffmpeg.read_frames(str(video)))) == 1 + 4


def test_saved_recording_reads_back_bit_for_bit(pulsed_arm, tmp_path):
    rec, _ = pulsed_arm
    rec.add_text("hub speed", np.linalg.norm(np.gradient(rec.q[:, :3], rec.t, axis=0), axis=1),
                 "m/s")
    back = Recording.from_parquet(rec.to_parquet(tmp_path / "r.parquet"))
    np.testing.assert_array_equal(back.q, rec.q)
    assert back.q_names == rec.q_names and back.vehicle == rec.vehicle
    for a, b in zip(back.loads, rec.loads):
        assert a.describe() == b.describe()
        np.testing.assert_array_equal(a.values, b.values)
    assert back.texts["hub speed"][1] == "m/s"
    with pytest.raises(ConfigurationError, match="not a video recording"):
        Recording.from_parquet(arm_thrusters_table(tmp_path))


def arm_thrusters_table(tmp_path: Path) -> Path:
    from mbsim.timeseries import write_parquet

    return write_parquet(tmp_path / "plain.parquet", {"t": np.arange(3.0), "x": np.ones(3)},
                         {"x": "m"})


def test_sampling_interpolates_states_and_holds_commands(pulsed_arm):
    rec, _ = pulsed_arm
    t0, t1 = rec.t[10], rec.t[11]
    mid = rec.sample(0.25 * t0 + 0.75 * t1)
    np.testing.assert_allclose(mid.q[:3], 0.25 * rec.q[10, :3] + 0.75 * rec.q[11, :3])
    assert abs(np.linalg.norm(mid.q[3:7]) - 1.0) < 1e-15
    for ld, value in zip(rec.loads, mid.loads):
        np.testing.assert_array_equal(value, ld.values[10])
    assert rec.sample(-5.0).t == rec.t[0] and rec.sample(1e9).t == rec.t[-1]


def test_errors_name_the_problem(arm_recordings, tmp_path, monkeypatch, capsys):
    rec = arm_recordings["mujoco"]
    with pytest.raises(ConfigurationError, match="must end in one of"):
        render_video(rec, tmp_path / "a.avi")
    with pytest.raises(ConfigurationError, match="even frame size"):
        render_video(rec, tmp_path / "a.mp4", width=63, height=48)
    with pytest.raises(ConfigurationError, match="camera 'side'"):
        FrameRenderer(rec, camera="side")
    with pytest.raises(ConfigurationError, match="overlays"):
        FrameRenderer(rec, overlays=["grid"])
    assert main(["run", "arm_thrusters", "--quick", "--out", str(tmp_path), "--video",
                 str(tmp_path / "v.gif"), "--video-text", "sigma_BR", "--video-size",
                 "64x48"]) == 2
    assert "saves no series 'sigma_BR'; it saves r_BN_N" in capsys.readouterr().err
    monkeypatch.setenv("MUJOCO_GL", "wgl")
    with pytest.raises(RenderingUnavailableError, match="'egl', 'osmesa' or 'glfw'"):
        video_gl.platform_name()
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.setattr(video_gl.ctypes.util, "find_library", lambda name: None)
    with pytest.raises(RenderingUnavailableError, match="apt install libegl1.*libosmesa6"):
        video_gl.platform_name()
