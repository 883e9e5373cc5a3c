"""Ocean waves: regular (Airy) waves and irregular seas from a JONSWAP or Pierson-Moskowitz spectrum.

A wave field is a set of linear (Airy) components in deep water. Component i has amplitude a_i [m],
angular frequency omega_i [rad/s], wavenumber k_i = omega_i^2 / g [rad/m], the direction beta_i it
travels toward [rad] (NED, from north, positive toward east) and a phase eps_i [rad]. With
``theta_i = k_i (x cos beta_i + y sin beta_i) - omega_i t + eps_i`` (x north, y east [m]):

* surface elevation, upward: ``eta = sum a_i cos(theta_i)`` [m];
* orbital velocity at depth z below the mean surface (NED, decaying as exp(-k z)):
  horizontal ``a omega e^{-k z} cos(theta)`` along beta, down ``-a omega e^{-k z} sin(theta)``;
* local acceleration: horizontal ``a omega^2 e^{-k z} sin(theta)`` along beta, down
  ``a omega^2 e^{-k z} cos(theta)``.

The engine plugin evaluates the same sums in C at every integrator stage (config key ``waves``,
see ``models/remus100/README.md``); this module builds the components and evaluates them in
Python for logging, tests and the assumptions study. Irregular seas are long-crested (one
direction) with random phases and frequencies drawn inside equal frequency bins, from a seed.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

#: spectra for irregular seas
SPECTRA = ("jonswap", "pierson_moskowitz")
#: frequency band of the irregular components, as multiples of the peak frequency
BAND = (0.5, 3.0)


@dataclasses.dataclass(frozen=True)
class WaveField:
    """Linear deep-water wave components.

    Attributes:
        components: (n, 5) array: amplitude [m], omega [rad/s], k [rad/m], direction [rad] (toward,
            from north, positive east), phase [rad].
    """

    components: np.ndarray

    def __post_init__(self):
        c = np.asarray(self.components, dtype=float).reshape(-1, 5)
        object.__setattr__(self, "components", c)

    @property
    def n(self) -> int:
        """Number of components."""
        return len(self.components)

    def config(self) -> str:
        """The plugin's ``waves`` config value (``none`` when there is no component)."""
        if not self.n:
            return "none"
        return "; ".join(" ".join(repr(float(v)) for v in row) for row in self.components)

    def _theta(self, t: float, north: float, east: float) -> np.ndarray:
        a, w, k, b, e = self.components.T
        return k * (north * np.cos(b) + east * np.sin(b)) - w * t + e

    def elevation(self, t: float, north: float, east: float) -> float:
        """Surface elevation, upward [m], at NED horizontal position (north, east) [m] and time t [s]."""
        return float(np.sum(self.components[:, 0] * np.cos(self._theta(t, north, east))))

    def kinematics(self, t: float, position_ned) -> tuple[np.ndarray, np.ndarray]:
        """Orbital velocity [m/s] and local acceleration [m/s^2], NED, at a point (depth clipped at 0)."""
        n, e, z = (float(v) for v in position_ned)
        a, w, k, b, _ = self.components.T
        th = self._theta(t, n, e)
        decay = a * w * np.exp(-k * max(z, 0.0))
        c, s = np.cos(th), np.sin(th)
        vel = np.array([np.sum(decay * c * np.cos(b)), np.sum(decay * c * np.sin(b)), -np.sum(decay * s)])
        acc = np.array(
            [np.sum(decay * w * s * np.cos(b)), np.sum(decay * w * s * np.sin(b)), np.sum(decay * w * c)]
        )
        return vel, acc

    @property
    def significant_height(self) -> float:
        """4 sqrt(m0), m0 = sum a_i^2 / 2 [m] (for a regular wave: 2 sqrt(2) a, not its height 2 a)."""
        return 4.0 * math.sqrt(0.5 * float(np.sum(self.components[:, 0] ** 2)))


NONE = WaveField(np.zeros((0, 5)))


def regular(
    height: float, period: float, direction: float = 0.0, phase: float = 0.0, *, g: float
) -> WaveField:
    """One Airy wave of crest-to-trough ``height`` [m] and ``period`` [s] toward ``direction`` [rad]."""
    omega = 2.0 * math.pi / period
    return WaveField(np.array([[0.5 * height, omega, omega * omega / g, direction, phase]]))


def spectral_density(
    omega: np.ndarray, hs: float, tp: float, spectrum: str, gamma: float = 3.3
) -> np.ndarray:
    """Wave spectrum S(omega) [m^2 s/rad] of significant height ``hs`` [m] and peak period ``tp`` [s].

    Pierson-Moskowitz in the Hs-Tp form and JONSWAP with peak enhancement ``gamma``, sigma 0.07 / 0.09
    and the normalising factor 1 - 0.287 ln(gamma) (DNV-RP-C205, sec. 3.5.5).
    """
    wp = 2.0 * math.pi / tp
    omega = np.asarray(omega, dtype=float)
    pm = 5.0 / 16.0 * hs**2 * wp**4 * omega**-5 * np.exp(-1.25 * (omega / wp) ** -4)
    if spectrum == "pierson_moskowitz":
        return pm
    if spectrum != "jonswap":
        raise ValueError(f"unknown spectrum {spectrum!r}; choose one of {', '.join(SPECTRA)}")
    sigma = np.where(omega <= wp, 0.07, 0.09)
    peak = gamma ** np.exp(-((omega - wp) ** 2) / (2 * sigma**2 * wp**2))
    return (1.0 - 0.287 * math.log(gamma)) * pm * peak


def irregular(
    hs: float,
    tp: float,
    *,
    spectrum: str = "jonswap",
    components: int = 32,
    direction: float = 0.0,
    seed: int = 0,
    gamma: float = 3.3,
    g: float,
) -> WaveField:
    """A long-crested irregular sea: ``components`` waves over :data:`BAND` times the peak frequency.

    Each component sits at a random frequency inside its equal-width bin (so the sea does not
    repeat) with amplitude sqrt(2 S(omega) d_omega) and a random phase; the same seed gives the same sea.
    """
    wp = 2.0 * math.pi / tp
    edges = np.linspace(BAND[0] * wp, BAND[1] * wp, components + 1)
    dw = edges[1] - edges[0]
    rng = np.random.default_rng(seed)
    omega = edges[:-1] + dw * rng.uniform(0.0, 1.0, components)
    phase = rng.uniform(0.0, 2.0 * math.pi, components)
    amp = np.sqrt(2.0 * spectral_density(omega, hs, tp, spectrum, gamma) * dw)
    return WaveField(np.column_stack([amp, omega, omega**2 / g, np.full(components, direction), phase]))
