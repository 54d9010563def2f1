r"""Allan variance of rate records, and the Allan variance of the noise models.

Closed forms (IEEE Std 952), for a rate record of sample time dt:

* white rate noise (angle random walk N, rad/sqrt(s)): :math:`N^2 / \tau`;
* rate random walk (K, rad/s/sqrt(s)): :math:`K^2 \tau / 3`;
* a first-order Gauss-Markov bias of standard deviation sigma and correlation
  time T: :func:`gauss_markov_allan_variance`, whose deviation peaks at
  ``GM_PEAK`` sigma near tau = 1.89 T;
* flicker (bias instability B): a flat deviation of ``FLICKER_FLOOR`` B.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar

from mbsim.errors import ConfigurationError

__all__ = ["allan_deviation", "gauss_markov_allan_variance", "GM_PEAK", "FLICKER_FLOOR"]

#: Allan deviation / B of flicker rate noise of bias instability B: sqrt(2 ln 2 / pi).
FLICKER_FLOOR = math.sqrt(2.0 * math.log(2.0) / math.pi)


def gauss_markov_allan_variance(tau: ArrayLike, sigma: float, T: float) -> NDArray[np.float64]:
    r"""Allan variance ((unit)^2) at cluster times tau (s) of a first-order
    Gauss-Markov process of standard deviation ``sigma`` and correlation time T (s):

    .. math:: \sigma_A^2(\tau) = \frac{2\sigma^2 T}{\tau}\Big[1 - \frac{T}{2\tau}
              \big(3 - 4e^{-\tau/T} + e^{-2\tau/T}\big)\Big]
    """
    x = np.asarray(tau, dtype=float) / T
    return 2.0 * sigma**2 / x * (1.0 - (3.0 - 4.0 * np.exp(-x) + np.exp(-2.0 * x)) / (2.0 * x))


def _gm_peak() -> float:
    best = minimize_scalar(lambda x: -float(gauss_markov_allan_variance(x, 1.0, 1.0)),
                           bounds=(0.5, 5.0), method="bounded", options={"xatol": 1e-10})
    return math.sqrt(-best.fun)


#: Peak Allan deviation of a Gauss-Markov process, per unit standard deviation (~0.6174).
GM_PEAK = _gm_peak()


def allan_deviation(rate: ArrayLike, dt: float, m: ArrayLike
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Overlapping Allan deviation of a rate record.

    Args:
        rate: (n,) samples (e.g. rad/s), each the mean over its sample time.
        dt: Sample time (s), > 0.
        m: Cluster sizes (samples), each 1 <= m < n / 2.

    Returns:
        ``(tau, adev)``: cluster times m dt (s) and the deviations (units of rate).
    """
    y = np.asarray(rate, dtype=float).reshape(-1)
    ms = np.asarray(m, dtype=np.int64).reshape(-1)
    if not dt > 0:
        raise ConfigurationError(f"allan_deviation: dt must be > 0, got {dt!r}")
    if ms.size == 0 or ms.min() < 1 or 2 * ms.max() >= y.size:
        raise ConfigurationError(f"allan_deviation: cluster sizes must lie in [1, {y.size // 2}), "
                         f"got {ms.min() if ms.size else None}..{ms.max() if ms.size else None}")
    theta = np.concatenate([[0.0], np.cumsum(y) * dt])
    adev = np.empty(ms.size)
    for k, mk in enumerate(ms):
        d = theta[2 * mk :] - 2.0 * theta[mk:-mk] + theta[: -2 * mk]
        tau = mk * dt
        adev[k] = math.sqrt(float(d @ d) / (2.0 * tau * tau * d.size))
    return (ms * dt).astype(float), adev
