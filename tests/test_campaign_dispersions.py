"""Dispersions draw what they say: moments and bounds of the scalar distributions,
the Haar angle law and the cap of UniformAttitude, the eigen-structure of Inertia,
offsets of Elements and KeyedOffsets; seeds are SeedSequence(seed).spawn(N)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from mbsim.attitude import sub_mrp
from mbsim.campaign import (
    Campaign,
    Elements,
    Inertia,
    KeyedOffsets,
    Normal,
    TruncatedNormal,
    Uniform,
    UniformAttitude,
)
from mbsim.errors import CampaignError
from mbsim.orbits import OrbitalElements
from mbsim.scenarios import rw_attitude_control as rw

N = 4000  # samples: a mean's standard error is sigma / 63


def samples(dist, n=N, seed=0):
    rng = np.random.default_rng(seed)
    return np.array([dist.draw(rng) for _ in range(n)])


def test_scalar_distributions_have_their_moments_and_bounds():
    u = samples(Uniform(-2.0, 4.0, shape=(2,)))
    assert u.shape == (N, 2) and u.min() >= -2.0 and u.max() < 4.0
    # mean 1, std sqrt(36/12) = 1.73: 5 standard errors is 0.14
    np.testing.assert_allclose(u.mean(axis=0), 1.0, atol=5 * math.sqrt(3.0 / N))
    n = samples(Normal(3.0, 0.5))
    assert abs(n.mean() - 3.0) < 5 * 0.5 / math.sqrt(N)
    assert abs(n.std() - 0.5) < 5 * 0.5 / math.sqrt(2 * N)
    t = samples(TruncatedNormal(0.0, 1.0, -0.5, 2.0))
    assert t.min() >= -0.5 and t.max() <= 2.0
    # The law of the truncated normal, not only its support (KS test).
    assert stats.kstest(t, stats.truncnorm(-0.5, 2.0).cdf).pvalue > 1e-3


@pytest.mark.parametrize("max_angle", [0.3, 4 * math.atan(0.3), math.pi])
def test_uniform_attitude_follows_the_haar_angle_law_within_its_cap(max_angle):
    about = np.array([0.1, -0.2, 0.05])
    sigma = samples(UniformAttitude(max_angle, about=about), n=2000)
    delta = np.array([sub_mrp(s, about) for s in sigma])  # the drawn rotation D
    phi = 4 * np.arctan(np.linalg.norm(delta, axis=1))
    assert phi.max() <= max_angle * (1 + 1e-12)
    # Haar measure on SO(3): angle density (1 - cos phi) / (max - sin max) on [0, max].
    cdf = lambda x: (x - np.sin(x)) / (max_angle - math.sin(max_angle))  # noqa: E731
    assert stats.kstest(phi, cdf).pvalue > 1e-3
    axes = delta / np.linalg.norm(delta, axis=1)[:, None]
    np.testing.assert_allclose(axes.mean(axis=0), 0.0, atol=5 / math.sqrt(3 * 2000))
    assert np.all(np.linalg.norm(sigma, axis=1) <= 1.0 + 1e-12)


def test_inertia_has_the_drawn_moments_about_axes_within_the_cap():
    dist = Inertia((900.0, 800.0, 600.0), Uniform(0.9, 1.1, shape=(3,)),
                   axes_max_angle=math.radians(5.0))
    rng = np.random.default_rng(3)
    for _ in range(200):
        I_B = dist.draw(rng)
        np.testing.assert_array_equal(I_B, I_B.T)
        moments, vectors = np.linalg.eigh(I_B)
        assert np.all((moments >= 0.9 * 600) & (moments <= 1.1 * 900))
        # Each principal axis is within 5 deg of a body axis.
        assert np.degrees(np.arccos(np.abs(vectors).max(axis=0))).max() <= 5.0 + 1e-9
    # With no scale and no rotation, the nominal matrix itself.
    np.testing.assert_array_equal(Inertia((3.0, 2.0, 2.0)).draw(rng), np.diag([3.0, 2.0, 2.0]))


def test_elements_and_keyed_offsets_add_their_offsets():
    nominal = OrbitalElements(a=7e6, e=0.01, i=0.5, raan=1.0, argp=2.0, f=3.0)
    rng = np.random.default_rng(1)
    drawn = Elements(nominal, {"a": Uniform(-1e3, 1e3), "f": Normal(0.0, 0.1)}).draw(rng)
    rng = np.random.default_rng(1)
    da, df = rng.uniform(-1e3, 1e3), rng.normal(0.0, 0.1)
    assert drawn == OrbitalElements(a=7e6 + da, e=0.01, i=0.5, raan=1.0, argp=2.0, f=3.0 + df)
    with pytest.raises(CampaignError, match="no element 'ecc'"):
        Elements(nominal, {"ecc": Uniform(0.0, 0.1)})
    offsets = KeyedOffsets({"x": 1.0, "y": 2.0}, Uniform(0.0, 0.5, shape=(2,)))
    value = offsets.draw(np.random.default_rng(2))
    assert list(value) == ["x", "y"] and 1.0 <= value["x"] < 1.5 and 2.0 <= value["y"] < 2.5


def test_bad_distributions_are_refused_naming_the_fault():
    with pytest.raises(CampaignError, match="high must exceed low"):
        Uniform(1.0, 1.0)
    with pytest.raises(CampaignError, match=r"low of shape \(2,\) does not fit shape=\(3,\)"):
        Uniform([0.0, 0.0], 1.0, shape=(3,))
    with pytest.raises(CampaignError, match="max_angle must be in"):
        UniformAttitude(4.0)
    with pytest.raises(CampaignError, match="principal moments must be > 0"):
        Inertia((1.0, -1.0, 1.0))


def test_run_i_draws_from_child_i_of_the_campaign_seed():
    campaign = Campaign(rw.build, duration=1.0, runs=5, seed=42,
                        dispersions={"u_max": Uniform(0.1, 0.3), "K": Normal(3.5, 0.1)})
    children = np.random.SeedSequence(42).spawn(5)
    for i, child in enumerate(children):
        rng = np.random.default_rng(child)
        assert campaign.draw(i) == {"u_max": rng.uniform(0.1, 0.3), "K": rng.normal(3.5, 0.1)}
    other = Campaign(rw.build, duration=1.0, runs=5, seed=43,
                     dispersions=campaign.dispersions)
    assert all(other.draw(i) != campaign.draw(i) for i in range(5))
    assert len({campaign.draw(i)["u_max"] for i in range(5)}) == 5


def test_campaign_definition_errors_name_the_fix():
    with pytest.raises(CampaignError, match=r"takes no parameter 'umax'.*did you mean 'u_max'"):
        Campaign(rw.build, duration=1.0, runs=2, seed=0, dispersions={"umax": Uniform(0, 1)})
    with pytest.raises(CampaignError, match="'u_max' is given more than once"):
        Campaign(rw.build, duration=1.0, runs=2, seed=0, dispersions={"u_max": Uniform(0, 1)},
                 parameters={"u_max": 0.2})
    with pytest.raises(CampaignError, match="metric 'status' has the name of a summary column"):
        Campaign(rw.build, duration=1.0, runs=2, seed=0, dispersions={},
                 metrics={"status": len})
    with pytest.raises(CampaignError, match="seed must be an integer"):
        Campaign(rw.build, duration=1.0, runs=2, seed=-1, dispersions={})
    with pytest.raises(CampaignError, match="not a Distribution"):
        Campaign(rw.build, duration=1.0, runs=2, seed=0, dispersions={"u_max": 0.2})


def test_seed_parameter_is_drawn_after_the_dispersions_from_the_run_generator():
    def build(backend: str = "mujoco", *, u_max: float = 0.2, noise_seed: int = 0) -> None:
        """A build with a noise seed (never called here)."""

    campaign = Campaign(build, duration=1.0, runs=3, seed=9, seed_parameter="noise_seed",
                        dispersions={"u_max": Uniform(0.1, 0.3)})
    for i in range(3):
        rng = np.random.default_rng(np.random.SeedSequence(9).spawn(3)[i])
        assert campaign.draw(i) == {"u_max": rng.uniform(0.1, 0.3),
                                    "noise_seed": int(rng.integers(2**63))}
    with pytest.raises(CampaignError, match="takes no parameter 'seed'"):
        Campaign(build, duration=1.0, runs=3, seed=9, seed_parameter="seed", dispersions={})
