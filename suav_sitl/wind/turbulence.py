"""Dryden continuous turbulence, low-altitude model of MIL-F-8785C.

The spectra are those of MIL-F-8785C, "Flying Qualities of Piloted Airplanes" (1980), in its own
form: L_v = L_u, and the lateral and vertical spectra carry L (not 2L). MIL-HDBK-1797 (1997)
writes the same spectra with L_v = L_u / 2 and L_w = h / 2 and 2L in their place; the two forms
describe one process. Every function here uses the MIL-F-8785C form.

The spec states the spectra over the spatial frequency Omega [rad/m] of a turbulence field that is
frozen in space. Under that (Taylor's) assumption the aircraft flies through the field at its
airspeed V, so it sees the temporal frequency omega = V Omega [rad/s] and the temporal spectrum
Phi(omega) = Phi(Omega) / V. The spec gives heights in feet; this module's API is SI (metres,
m/s) and converts internally.
"""

from __future__ import annotations

import numpy as np

FOOT = 0.3048  # m
KNOT = 0.514444  # m/s

TURBULENCE_LEVELS = ("none", "light", "moderate", "severe")

# Wind speed 20 ft above the ground, W_20 [m/s]: the low-altitude intensity reference of
# MIL-F-8785C (light 15 kt, moderate 30 kt, severe 45 kt).
WIND_AT_20FT = {"none": 0.0, "light": 15 * KNOT, "moderate": 30 * KNOT, "severe": 45 * KNOT}

_MIN_HEIGHT_FT = 10.0  # the low-altitude formulas hold from 10 ft; lower heights clamp to it
_MAX_HEIGHT_FT = 1000.0  # the low-altitude model ends here
#: The height [m] (1000 ft) below which the low-altitude model holds.
LOW_ALTITUDE_CEILING = _MAX_HEIGHT_FT * FOOT

_SQRT3 = np.sqrt(3.0)


def _height_factor(height: float) -> float:
    """(0.177 + 0.000823 h) with h the height in ft, clamped to [10, 1000) ft; height in m."""
    h_ft = float(height) / FOOT
    if not np.isfinite(h_ft) or h_ft >= _MAX_HEIGHT_FT:
        raise ValueError(
            f"height {height} m is not below {_MAX_HEIGHT_FT * FOOT:.1f} m (1000 ft): only the "
            "low-altitude Dryden model is implemented, for low-altitude flights"
        )
    return 0.177 + 0.000823 * max(h_ft, _MIN_HEIGHT_FT)


def low_altitude_scales(height: float) -> tuple[float, float, float]:
    """Turbulence scale lengths (L_u, L_v, L_w) [m] at a height [m] above the ground.

    MIL-F-8785C low-altitude form (h < 1000 ft, h in ft): L_w = h and
    L_u = L_v = h / (0.177 + 0.000823 h)^1.2. Heights below 10 ft clamp to 10 ft; a height of
    1000 ft (304.8 m) or more raises ValueError, since our flights are low altitude.
    """
    factor = _height_factor(height)
    h_ft = max(float(height) / FOOT, _MIN_HEIGHT_FT)
    l_u = h_ft / factor**1.2 * FOOT
    return l_u, l_u, h_ft * FOOT


def low_altitude_intensities(level: str, height: float) -> tuple[float, float, float]:
    """Turbulence intensities (sigma_u, sigma_v, sigma_w) [m/s] at a height [m].

    MIL-F-8785C low-altitude form: sigma_w = 0.1 W_20 and
    sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4 (h in ft, clamped as in
    `low_altitude_scales`), with W_20 the wind 20 ft above the ground for `level`.
    """
    if level not in WIND_AT_20FT:
        raise ValueError(
            f"unknown turbulence level {level!r}; choose one of {', '.join(TURBULENCE_LEVELS)}"
        )
    sigma_w = 0.1 * WIND_AT_20FT[level]
    sigma_u = sigma_w / _height_factor(height) ** 0.4
    return sigma_u, sigma_u, sigma_w


def dryden_psd(
    component: str, omega: np.ndarray, sigma: float, scale: float, airspeed: float
) -> np.ndarray:
    """One-sided temporal Dryden PSD Phi(omega) [(m/s)^2 / (rad/s)] (MIL-F-8785C form).

    One-sided: the integral of Phi over omega in [0, inf) is sigma^2. With Omega = omega / V
    [rad/m] and L = `scale` [m], V = `airspeed` [m/s]:
      u:    Phi = sigma^2 (2 L / (pi V)) / (1 + (L Omega)^2)
      v, w: Phi = sigma^2 (L / (pi V)) (1 + 3 (L Omega)^2) / (1 + (L Omega)^2)^2
    `omega` is the temporal angular frequency [rad/s]; `sigma` is in m/s.
    """
    x2 = (scale * np.asarray(omega, dtype=float) / airspeed) ** 2
    base = sigma**2 * scale / (np.pi * airspeed)
    if component == "u":
        return 2.0 * base / (1.0 + x2)
    if component in ("v", "w"):
        return base * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2
    raise ValueError(f"unknown turbulence component {component!r}; choose one of u, v, w")


def _lateral_filter(time_constant: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, c) of the second-order Dryden filter for v or w, for sigma = 1.

    A cascade of two equal lags T = L / V driven by unit white noise (E[n(t) n(t')] =
    delta(t - t')): T x2' = -x2 + sqrt(2 T) n (unit variance), T x1' = x2 - x1, and the output
    c . x = (x1 + sqrt(3) T x1') / sqrt(2), which is the Dryden filter
    sqrt(T) (1 + sqrt(3) T s) / (1 + T s)^2. A is upper triangular, so is expm(A dt).
    """
    t = time_constant
    a = np.array([[-1.0, 1.0], [0.0, -1.0]]) / t
    b = np.array([[0.0], [np.sqrt(2.0 / t)]])
    c = np.array([1.0 - _SQRT3, _SQRT3]) / np.sqrt(2.0)
    return a, b, c


def _discretise(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation (Phi, Q) of x' = A x + B n at step dt [s], Q by Van Loan's method.

    Van Loan (1978): expm([[-A, B B^T], [0, A^T]] dt) = [[., F], [0, G]] with Phi = G^T and
    Q = Phi F, the covariance of the noise accumulated over one step.
    """
    from scipy.linalg import expm  # here, not on top: reading a scenario needs no scipy

    n = a.shape[0]
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -a
    m[:n, n:] = b @ b.T
    m[n:, n:] = a.T
    e = expm(m * dt)
    phi = e[n:, n:].T
    return phi, phi @ e[:n, n:]


def _ar1_path(pole: float, drive: np.ndarray, x0: float) -> tuple[np.ndarray, float]:
    """States x_0..x_{n-1} and x_n of x_{k+1} = pole x_k + drive_k from x_0 = x0."""
    from scipy.signal import lfilter

    after, _ = lfilter([1.0], [1.0, -pole], drive, zi=[pole * x0])
    return np.concatenate(([x0], after[:-1])), float(after[-1])


def _lateral_path(
    phi: np.ndarray, chol_q: np.ndarray, x0: np.ndarray, z: np.ndarray
) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
    """States (x1, x2) at steps 0..n-1 and the state at step n of x_{k+1} = Phi x_k + chol_Q z_k.

    Phi is upper triangular (the cascade of `_lateral_filter`), so x2 is an AR(1) and x1 an AR(1)
    driven by x2; `z` holds the two unit normals of each step in its first two columns.
    """
    e1 = chol_q[0, 0] * z[:, 0]
    e2 = chol_q[1, 0] * z[:, 0] + chol_q[1, 1] * z[:, 1]
    x2, x2_end = _ar1_path(phi[1, 1], e2, x0[1])
    x1, x1_end = _ar1_path(phi[0, 0], phi[0, 1] * x2 + e1, x0[0])
    return (x1, x2), np.array([x1_end, x2_end])


class DrydenTurbulence:
    """Low-altitude Dryden turbulence (MIL-F-8785C) sampled at a fixed step, seeded.

    Components: u along the mean wind, v across it to the right, w up [m/s]. The aircraft flies
    through a frozen field at `airspeed` V [m/s], which sets the time constants L / V. Each
    component is the exact discretisation at step `dt` [s] of its shaping filter: u an AR(1)
    with a = exp(-V dt / L_u) and innovation variance sigma_u^2 (1 - a^2); v and w the two-state
    filter of `_lateral_filter`, Phi = expm(A dt) and Q by Van Loan's method, drawn through the
    Cholesky factor of Q. The state starts in its stationary distribution, so the variance is
    right from the first sample.

    Random numbers: `np.random.default_rng(seed)`; the constructor draws the initial state as
    one `standard_normal(5)`, and each `sample(n)` draws one `standard_normal((n, 5))`, columns
    [u, v_1, v_2, w_1, w_2]. Level "none" gives zeros and draws nothing.

    Attributes: `sigma` (sigma_u, sigma_v, sigma_w) [m/s] and `scales` (L_u, L_v, L_w) [m].
    """

    def __init__(self, level: str, height: float, airspeed: float, dt: float, seed: int) -> None:
        if not airspeed > 0.0 or not dt > 0.0:
            raise ValueError(f"airspeed ({airspeed} m/s) and dt ({dt} s) must be positive")
        self.sigma = np.array(low_altitude_intensities(level, height))
        self.scales = np.array(low_altitude_scales(height))
        self._calm = level == "none"
        if self._calm:
            return
        self._rng = np.random.default_rng(seed)
        t = self.scales / airspeed
        self._pole_u = float(np.exp(-dt / t[0]))
        self._step_u = self.sigma[0] * float(np.sqrt(-np.expm1(-2.0 * dt / t[0])))
        self._lateral = [self._lateral_model(t_i, dt) for t_i in t[1:]]
        z0 = self._rng.standard_normal(5)
        self._x_u = self.sigma[0] * z0[0]
        self._x_vw = [model[3] @ z0[1 + 2 * i : 3 + 2 * i] for i, model in enumerate(self._lateral)]

    @staticmethod
    def _lateral_model(time_constant: float, dt: float) -> tuple[np.ndarray, ...]:
        """(Phi, chol Q, c, chol P): step, noise factor, output row, stationary-state factor."""
        from scipy.linalg import cholesky, solve_continuous_lyapunov

        a, b, c = _lateral_filter(time_constant)
        phi, q = _discretise(a, b, dt)
        p = solve_continuous_lyapunov(a, -b @ b.T)
        return phi, cholesky(q, lower=True), c, cholesky(p, lower=True)

    def sample(self, n: int) -> np.ndarray:
        """The next `n` samples, shape (n, 3), columns (u, v, w) [m/s], continuing the process."""
        if n < 0:
            raise ValueError(f"number of samples must be >= 0, got {n}")
        out = np.zeros((n, 3))
        if self._calm or n == 0:
            return out
        z = self._rng.standard_normal((n, 5))
        out[:, 0], self._x_u = _ar1_path(self._pole_u, self._step_u * z[:, 0], self._x_u)
        for i, (phi, chol_q, c, _) in enumerate(self._lateral):
            states, self._x_vw[i] = _lateral_path(phi, chol_q, self._x_vw[i], z[:, 1 + 2 * i :])
            out[:, 1 + i] = self.sigma[1 + i] * (c[0] * states[0] + c[1] * states[1])
        return out
