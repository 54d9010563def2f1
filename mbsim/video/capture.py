"""capture(): record, for a video, the simulation that a block of code runs.

``with capture(**options) as captured: run_scenario()`` attaches a
:class:`~mbsim.video.VideoRecorder` (with ``options``) to the simulation initialized
in the block, and to its one scene; ``captured.recording()`` then gives what it
recorded. This is how ``mbsim run NAME --video`` records any scenario, the paper's
and a user's, without the scenario knowing (``mbsim.simulation.INITIALIZE_HOOKS``).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from mbsim import simulation
from mbsim.errors import ConfigurationError
from mbsim.video.recorder import VideoRecorder
from mbsim.video.recording import Recording

__all__ = ["Captured", "capture"]


class Captured:
    """The recorders a :func:`capture` block attached, one per simulation initialized
    in it; the video shows the first that ran (a scenario that designs on one
    simulation, or compares runs, initializes several: rw_lqr_attitude)."""

    def __init__(self, options: dict[str, Any]) -> None:
        self.options = options
        self.recorders: list[VideoRecorder] = []

    def _attach(self, sim: simulation.Simulation) -> None:
        from mbsim.scene import Scene

        scenes = [obj for obj in sim.dynamic_objects if isinstance(obj, Scene)]
        if len(scenes) != 1:
            raise ConfigurationError(f"video: the simulation has {len(scenes)} scenes; a video "
                                     "records one (record each with VideoRecorder)")
        self.recorders.append(VideoRecorder(sim, scenes[0], **self.options))

    @property
    def recorder(self) -> VideoRecorder:
        """The recorder of the first simulation that ran; ConfigurationError if none did."""
        for recorder in self.recorders:
            if recorder.samples() > 1:
                return recorder
        raise ConfigurationError("video: the scenario ran no simulation, so there is nothing "
                                 "to show")

    def recording(self) -> Recording:
        """What :attr:`recorder` recorded."""
        return self.recorder.recording()


@contextmanager
def capture(**options: Any) -> Iterator[Captured]:
    """Record the simulation initialized inside the block (``options`` go to VideoRecorder)."""
    captured = Captured(options)
    simulation.INITIALIZE_HOOKS.append(captured._attach)
    try:
        yield captured
    finally:
        simulation.INITIALIZE_HOOKS.remove(captured._attach)
