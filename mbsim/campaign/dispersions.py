"""Dispersions: the distributions a campaign draws a build parameter from.

A campaign maps build parameters to distributions, ``{"u_max": Uniform(0.18, 0.22)}``;
run i draws them in that order from its own generator
(``numpy.random.SeedSequence(seed).spawn(N)[i]``, see :mod:`mbsim.campaign.campaign`).
Every distribution has ``draw(rng)``, the value given to the parameter (a float, an
array of ``shape``, an MRP, an inertia matrix, orbital elements), and ``describe()``,
its definition as plain data (the campaign's manifest holds it).
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mbsim.attitude import add_mrp, mrp_to_dcm
from mbsim.errors import CampaignError
from mbsim.orbits import OrbitalElements
from mbsim.timeseries import component_names

__all__ = ["Distribution", "Elements", "Inertia", "KeyedOffsets", "Normal", "TruncatedNormal",
           "Uniform", "UniformAttitude", "columns_of"]


class Distribution(ABC):
    """What a build parameter is drawn from."""

    @abstractmethod
    def draw(self, rng: np.random.Generator) -> Any:
        """One value (the parameter's, in its unit)."""

    def describe(self) -> dict[str, Any]:
        """The distribution's definition as plain data: its class and fields."""
        out: dict[str, Any] = {"kind": type(self).__name__}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            out[f.name] = value.describe() if isinstance(value, Distribution) else value
        return out


def _shaped(owner: str, shape: tuple[int, ...], **values: ArrayLike) -> tuple[int, ...]:
    """``shape`` as a tuple, after checking every value broadcasts to it (finite)."""
    shape = tuple(int(n) for n in shape)
    for name, value in values.items():
        array = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(array)):
            raise CampaignError(f"{owner}: {name} must be finite, got {value!r}")
        try:
            np.broadcast_to(array, shape)
        except ValueError:
            raise CampaignError(f"{owner}: {name} of shape {array.shape} does not fit "
                                f"shape={shape}") from None
    return shape


def _value(sample: np.ndarray | float, shape: tuple[int, ...]) -> Any:
    return float(sample) if shape == () else np.asarray(sample, dtype=float)


@dataclass(frozen=True)
class Uniform(Distribution):
    """Uniform on [low, high) (each component, for a ``shape``); units of the parameter."""

    low: Any
    high: Any
    shape: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "shape", _shaped("Uniform", self.shape, low=self.low,
                                                  high=self.high))
        if np.any(np.asarray(self.high, dtype=float) <= np.asarray(self.low, dtype=float)):
            raise CampaignError(f"Uniform: high must exceed low, got low={self.low!r}, "
                                f"high={self.high!r}")

    def draw(self, rng: np.random.Generator) -> Any:
        return _value(rng.uniform(self.low, self.high, self.shape or None), self.shape)


@dataclass(frozen=True)
class Normal(Distribution):
    """Normal with ``mean`` and standard deviation ``std`` (each component, for a ``shape``)."""

    mean: Any
    std: Any
    shape: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "shape", _shaped("Normal", self.shape, mean=self.mean,
                                                  std=self.std))
        if np.any(np.asarray(self.std, dtype=float) < 0):
            raise CampaignError(f"Normal: std must be >= 0, got {self.std!r}")

    def draw(self, rng: np.random.Generator) -> Any:
        return _value(rng.normal(self.mean, self.std, self.shape or None), self.shape)


@dataclass(frozen=True)
class TruncatedNormal(Distribution):
    """A normal of ``mean`` and ``std`` restricted to [low, high] (redrawn outside it,
    in distribution: scipy's ``truncnorm``); each component, for a ``shape``."""

    mean: Any
    std: Any
    low: Any
    high: Any
    shape: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "shape", _shaped(
            "TruncatedNormal", self.shape, mean=self.mean, std=self.std, low=self.low,
            high=self.high))
        if np.any(np.asarray(self.std, dtype=float) <= 0):
            raise CampaignError(f"TruncatedNormal: std must be > 0, got {self.std!r}")
        if np.any(np.asarray(self.high, dtype=float) <= np.asarray(self.low, dtype=float)):
            raise CampaignError("TruncatedNormal: high must exceed low")

    def draw(self, rng: np.random.Generator) -> Any:
        from scipy.stats import truncnorm

        mean, std = np.asarray(self.mean, dtype=float), np.asarray(self.std, dtype=float)
        a = (np.asarray(self.low, dtype=float) - mean) / std
        b = (np.asarray(self.high, dtype=float) - mean) / std
        sample = truncnorm.rvs(a, b, loc=mean, scale=std, size=self.shape or None,
                               random_state=rng)
        return _value(sample, self.shape)


@dataclass(frozen=True)
class UniformAttitude(Distribution):
    """An MRP ``sigma`` (3,) rotated from ``about`` by a rotation drawn uniformly (Haar
    measure) among those of angle <= ``max_angle`` (rad, <= pi; pi: any attitude).

    The rotation D has a uniform axis and an angle phi of density proportional to
    1 - cos(phi) on [0, max_angle]; ``[BN] = [D][about]`` (``add_mrp(about, sigma_D)``),
    so D is about the axes of the nominal attitude. |sigma| <= 1.
    """

    max_angle: float
    about: Any = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not 0.0 <= self.max_angle <= math.pi:
            raise CampaignError(f"UniformAttitude: max_angle must be in [0, pi] rad, got "
                                f"{self.max_angle!r}")
        _shaped("UniformAttitude", (3,), about=self.about)

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        phi = _haar_angle(float(rng.uniform()), self.max_angle)
        return add_mrp(np.asarray(self.about, dtype=float), math.tan(phi / 4.0) * axis)


def _haar_angle(u: float, max_angle: float) -> float:
    """The angle at quantile ``u`` of the density 1 - cos(phi) on [0, max_angle]:
    the root of phi - sin(phi) = u (max_angle - sin(max_angle))."""
    from scipy.optimize import brentq

    target = u * (max_angle - math.sin(max_angle))
    if target <= 0.0:
        return 0.0
    return float(brentq(lambda phi: phi - math.sin(phi) - target, 0.0, max_angle,
                        xtol=1e-15, rtol=4 * np.finfo(float).eps))


@dataclass(frozen=True)
class Inertia(Distribution):
    """An inertia matrix (3, 3) (kg m^2): principal moments ``principal`` (3,) scaled by
    factors drawn from ``scale`` (a distribution of shape (3,), or None: the nominal
    moments), about principal axes rotated from the body axes by a
    :class:`UniformAttitude` of ``axes_max_angle`` (rad; 0: the body axes).

    ``I_B = [BP] diag(moments) [BP]^T``. Moments that break the triangle inequality
    make no rigid body: the build that receives them fails, and the run is recorded
    as failed with that error.
    """

    principal: Any
    scale: Distribution | None = None
    axes_max_angle: float = 0.0

    def __post_init__(self) -> None:
        _shaped("Inertia", (3,), principal=self.principal)
        if np.any(np.asarray(self.principal, dtype=float) <= 0):
            raise CampaignError(f"Inertia: principal moments must be > 0 kg m^2, got "
                                f"{self.principal!r}")
        UniformAttitude(self.axes_max_angle)  # checks the angle

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        moments = np.asarray(self.principal, dtype=float)
        if self.scale is not None:
            factor = np.asarray(self.scale.draw(rng), dtype=float)
            if factor.shape not in ((), (3,)):
                raise CampaignError(f"Inertia: scale drew shape {factor.shape}; give a "
                                    "distribution of shape (3,) or ()")
            moments = moments * factor
        if self.axes_max_angle == 0.0:
            return np.diag(moments)
        BP = mrp_to_dcm(UniformAttitude(self.axes_max_angle).draw(rng)).T
        I_B = BP @ np.diag(moments) @ BP.T
        return 0.5 * (I_B + I_B.T)


@dataclass(frozen=True)
class Elements(Distribution):
    """Orbital elements (:class:`~mbsim.orbits.OrbitalElements`): ``nominal`` plus an offset
    drawn for each element named in ``offsets`` (a, m; e, -; i, raan, argp, f, rad)."""

    nominal: OrbitalElements
    offsets: Mapping[str, Distribution] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = [f.name for f in dataclasses.fields(OrbitalElements)]
        unknown = [k for k in self.offsets if k not in names]
        if unknown:
            raise CampaignError(f"Elements: no element {unknown[0]!r}; the elements are "
                                f"{', '.join(names)}")

    def draw(self, rng: np.random.Generator) -> OrbitalElements:
        changes = {}
        for name, dist in self.offsets.items():
            offset = dist.draw(rng)
            if np.shape(offset) != ():
                raise CampaignError(f"Elements: the offset of {name} must be a scalar "
                                    "distribution")
            changes[name] = getattr(self.nominal, name) + float(offset)
        return dataclasses.replace(self.nominal, **changes)

    def describe(self) -> dict[str, Any]:
        return {"kind": "Elements", "nominal": dataclasses.asdict(self.nominal),
                "offsets": {k: d.describe() for k, d in self.offsets.items()}}


@dataclass(frozen=True)
class KeyedOffsets(Distribution):
    """A dict parameter (key -> value, as the branching panels' ``stowed`` angles):
    ``nominal`` plus offsets drawn from ``offset``, a distribution of shape
    ``(len(nominal),)``, one per key in the order of ``nominal``."""

    nominal: Mapping[str, float]
    offset: Distribution

    def draw(self, rng: np.random.Generator) -> dict[str, float]:
        offsets = np.asarray(self.offset.draw(rng), dtype=float)
        if offsets.shape != (len(self.nominal),):
            raise CampaignError(f"KeyedOffsets: offset drew shape {offsets.shape}; give a "
                                f"distribution of shape ({len(self.nominal)},)")
        return {k: float(v) + float(d) for (k, v), d in zip(self.nominal.items(), offsets)}

    def describe(self) -> dict[str, Any]:
        return {"kind": "KeyedOffsets", "nominal": {k: float(v) for k, v in self.nominal.items()},
                "offset": self.offset.describe()}


def columns_of(name: str, value: Any) -> dict[str, float]:
    """A drawn value as summary columns: a scalar is ``name``; an array's components are
    named as :mod:`mbsim.timeseries` names them (``sigma_BN_1``, ``I_B_11``); orbital
    elements are ``name_a``, ``name_e``, ...; a dict's values ``name_KEY``."""
    if isinstance(value, Mapping):
        return {f"{name}_{k}": float(v) for k, v in value.items()}
    if isinstance(value, OrbitalElements):
        return {f"{name}_{k}": float(v) for k, v in dataclasses.asdict(value).items()}
    array = np.asarray(value, dtype=float)
    return dict(zip(component_names(name, array.shape), array.ravel().tolist()))
