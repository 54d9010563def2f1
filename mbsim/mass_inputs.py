"""Time-varying mass properties of a scene's bodies (the paper's Eq. 3).

A body takes its mass, CoM and inertia either as absolute values
(``mass_properties_in_msg``, read at every evaluation) or as rates
(``derivative_mass_properties_in_msg``, MassPropertiesRateMsg: kg/s, m/s,
kg m^2/s), which make them 13 integrated states of the scene:
[mass, c_B (3), I_B (9)].
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from mbsim.compiled.layouts import MassChecks
from mbsim.errors import ConfigurationError

if TYPE_CHECKING:
    from mbsim.backends.base import MultibodyBackend
    from mbsim.handles import Body

__all__ = ["MassInputs"]


class MassInputs:
    """The bodies with linked mass-property inputs, and the states of their rates.

    ``changed(body, com_moved)`` is called when a body's mass properties changed
    in the backend (the scene updates its total mass, and moves the body's CoM
    frame with a moved CoM).
    """

    def __init__(self, backend: MultibodyBackend,
                 changed: Callable[[Body, bool], None]) -> None:
        self._backend = backend
        self._changed = changed
        self._absolute: list[Body] = []
        self._states: dict[int, tuple[Body, Any]] = {}
        # Flags of bind, read on the per-evaluation path (plain attributes: cheaper
        # than properties there).
        #: Whether any body takes mass inputs (each evaluation then applies them).
        self.active = False
        #: Whether any body reads absolute values (the dynamics task may write them).
        self.has_absolute = False
        #: Whether any body integrates rates (each evaluation writes their derivatives).
        self.has_rates = False

    def bind(self, bodies: list[Body], initialized: bool,
             register_state: Callable[[str, int, np.ndarray], Any]) -> None:
        """The inputs of ``bodies`` as linked now; a rate linked for the first
        time registers the body's state (``register_state(name, size, initial)``),
        which only an uninitialized scene can do."""
        self._absolute = [b for b in bodies if b.mass_properties_in_msg.is_linked()]
        for b in bodies:
            linked = b.derivative_mass_properties_in_msg.is_linked()
            if linked and b.id not in self._states:
                if initialized:
                    raise ConfigurationError(
                        f"{b.name}.derivative_mass_properties_in_msg: link mass-property rates "
                        "before initialize(); they add integrated states")
                m, c, inertia = self._backend.body_mass_properties(b.id)
                self._states[b.id] = (b, register_state(
                    f"{b.name}.mass_properties", 13, np.concatenate([[m], c, inertia.ravel()])))
            if b.mass_properties_in_msg.is_linked() and linked:
                raise ConfigurationError(
                    f"body {b.name!r}: link mass_properties_in_msg or "
                    "derivative_mass_properties_in_msg, not both")
        self.has_absolute, self.has_rates = bool(self._absolute), bool(self._states)
        self.active = self.has_absolute or self.has_rates

    def checks(self, n_y: int) -> MassChecks:
        """The absolute inputs as a fused evaluation compares them, for a state of
        ``n_y`` (the rate inputs are states, which a fused evaluation does not
        integrate)."""
        sources = []
        for b in self._absolute:
            source = b.mass_properties_in_msg.source
            if source is None:
                raise ConfigurationError(f"{b.name}.mass_properties_in_msg was unlinked after the "
                                         "scene planned its evaluation; relink it or rebuild")
            sources.append(source.buffer.ctypes.data)
        return MassChecks(np.array([b.id for b in self._absolute], dtype=np.int64),
                          np.array(sources, dtype=np.int64), np.zeros(1, dtype=np.int64),
                          np.zeros(n_y), np.zeros((len(sources), 14)))

    def apply(self, t: float) -> None:
        """Every body's current mass properties into the backend."""
        for body in self._absolute:
            p = body.mass_properties_in_msg.read()
            self._set(body, float(p.mass), p.c_B, p.I_B, t)
        for body, state in self._states.values():
            x = state.value
            self._set(body, float(x[0]), x[1:4], x[4:].reshape(3, 3), t)

    def set_current(self, body: Body, mass: float, com_B: np.ndarray, inertia: np.ndarray,
                    t: float) -> None:
        """A body's mass properties set by the user (``Body.set_mass_properties``),
        into its rate states if it has them, and into the backend."""
        if body.mass_properties_in_msg.is_linked():
            raise ConfigurationError(
                f"{body.name}.mass_properties_in_msg is linked and sets the body's mass "
                "properties at every evaluation: write that message instead, or unsubscribe it")
        entry = self._states.get(body.id)
        if entry is not None:
            entry[1].value[:] = np.concatenate([[mass], com_B, inertia.ravel()])
        self._set(body, mass, com_B, inertia, t)

    def _set(self, body: Body, mass: float, com_B: np.ndarray, inertia: np.ndarray,
             t: float) -> None:
        # Compare with the backend, not with the output message: a checkpoint
        # restores messages, the backend's model only through this call.
        be = self._backend
        m0, c0, i0 = be.body_mass_properties(body.id)
        if mass == m0 and np.array_equal(com_B, c0) and np.array_equal(inertia, i0):
            return
        be.set_body_mass_properties(body.id, mass, com_B, inertia)
        self._changed(body, not np.array_equal(com_B, c0))
        body.mass_properties_out_msg.write(time=t, mass=mass, c_B=com_B, I_B=inertia)

    def write_rates(self) -> None:
        """The rate states' derivatives from the rate inputs."""
        for body, state in self._states.values():
            rate = body.derivative_mass_properties_in_msg.read()
            d = state.derivative
            d[0] = rate.mass_dot
            d[1:4] = rate.c_B_dot
            if np.any(rate.I_B_dot) or rate.mass_dot == 0.0:
                d[4:] = rate.I_B_dot.ravel()
            else:
                # A mass rate alone scales the inertia with the mass (uniform depletion).
                d[4:] = state.value[4:] * (float(rate.mass_dot) / state.value[0])
