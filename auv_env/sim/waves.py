"""Ocean waves: regular (Airy) waves and irregular seas from a JONSWAP or Pierson-Moskowitz spectrum.

A wave field is a set of linear (Airy) components over water of depth h [m] (the sea floor's NED
depth; infinite without a floor). Component i has amplitude a_i [m], angular frequency omega_i
[rad/s], the wavenumber k_i [rad/m] of the dispersion relation ``omega^2 = g k tanh(k h)``
(``omega^2 / g`` in deep water), the direction beta_i it travels toward [rad] (NED, from north,
positive toward east) and a phase eps_i [rad]. With
``theta_i = k_i (x cos beta_i + y sin beta_i) - omega_i t + eps_i`` (x north, y east [m]) and the
depth profiles at depth z below the mean surface (0 <= z <= h)::

    C(z) = cosh(k (h - z)) / sinh(k h),   S(z) = sinh(k (h - z)) / sinh(k h)

(both exp(-k z) in deep water; S(h) = 0: no flow through the floor):

* surface elevation, upward: ``eta = sum a_i cos(theta_i)`` [m];
* orbital velocity: horizontal ``a omega C(z) cos(theta)`` along beta, down
  ``-a omega S(z) sin(theta)``;
* local acceleration: horizontal ``a omega^2 C(z) sin(theta)`` along beta, down
  ``a omega^2 S(z) cos(theta)``;
* dynamic pressure ``rho g a cosh(k (h - z)) / cosh(k h) cos(theta)``, whose gradient is
  ``-rho`` times the local acceleration (the Froude-Krylov force, which the plugin applies as the
  displaced mass times the acceleration).

The profiles are evaluated as ``(e^{-k z} +- e^{-k (2 h - z)}) / (1 - e^{-2 k h})``, exact for every
k h and exactly e^{-k z} for h = inf. The engine plugin evaluates the same sums in C at every
integrator stage (config keys ``waves`` and ``water_depth``, see ``models/remus100/README.md``);
this module builds the components and evaluates them in Python for logging, tests, the bound's
vertical-plane model and the assumptions study. Irregular seas are long-crested (one direction):
each component carries the energy of its whole frequency bin (the spectrum integrated over the
bin), at a random frequency inside the bin and a random phase, from a seed; so every seed's sea
has the same significant height, that of the spectrum over :data:`BAND`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

#: spectra for irregular seas
SPECTRA = ("jonswap", "pierson_moskowitz")
#: frequency band of the irregular components, as multiples of the peak frequency
BAND = (0.5, 3.0)


def wavenumber(omega, g: float, depth: float = math.inf) -> np.ndarray:
    """The wavenumber k [rad/m] of ``omega^2 = g k tanh(k h)`` at ``omega`` [rad/s], water depth h [m].

    Deep water (h = inf): ``omega^2 / g`` exactly. Otherwise Newton's method on
    ``x tanh(x) = omega^2 h / g`` for x = k h, from Guo's (2002) explicit approximation, to the
    last bits of a double.
    """
    omega = np.asarray(omega, dtype=float)
    deep = omega * omega / g
    if math.isinf(depth):
        return deep
    if not depth > 0:
        raise ValueError(f"water depth must be a positive number of metres, got {depth!r}")
    y = deep * depth
    x = y * (1.0 - np.exp(-(y**1.25))) ** -0.4
    for _ in range(50):
        th = np.tanh(x)
        step = (x * th - y) / (th + x * (1.0 - th * th))
        x = x - step
        if np.all(np.abs(step) <= 1e-15 * x):
            break
    return x / depth


def profiles(k, z, depth: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
    """(C, S) = (cosh, sinh)(k (h - z)) / sinh(k h) at depth z [m] below the mean surface (clipped to [0, h]).

    The horizontal and vertical profiles of the orbital velocity and acceleration; both exp(-k z)
    for h = inf (exactly). Evaluated without overflow for any k h.
    """
    k = np.asarray(k, dtype=float)
    z = min(max(float(z), 0.0), depth)
    ez = np.exp(-k * z)
    if math.isinf(depth):
        return ez, ez
    eb = np.exp(-k * (2.0 * depth - z))
    den = 1.0 - np.exp(-2.0 * k * depth)
    return (ez + eb) / den, (ez - eb) / den


@dataclasses.dataclass(frozen=True)
class WaveField:
    """Linear wave components over water of depth ``depth``.

    Attributes:
        components: (n, 5) array: amplitude [m], omega [rad/s], k [rad/m], direction [rad] (toward,
            from north, positive east), phase [rad].
        depth: water depth h [m] (the sea floor's NED depth); inf: deep water.
    """

    components: np.ndarray
    depth: float = math.inf

    def __post_init__(self):
        c = np.asarray(self.components, dtype=float).reshape(-1, 5)
        object.__setattr__(self, "components", c)
        object.__setattr__(self, "depth", float(self.depth))
        if not self.depth > 0:
            raise ValueError(f"water depth must be a positive number of metres, got {self.depth!r}")

    def at_depth(self, depth: float | None) -> WaveField:
        """The same components (amplitude, frequency, direction, phase) over water of ``depth`` [m].

        The wavenumbers follow from the dispersion relation with the g the components were built
        with (``omega^2 / (k tanh(k h))``); None or inf: deep water.
        """
        depth = math.inf if depth is None else float(depth)
        if depth == self.depth or not self.n:
            return self if depth == self.depth else WaveField(self.components, depth)
        a, w, k, b, e = self.components.T
        g = float(np.mean(w * w / (k * np.tanh(k * self.depth))))
        return WaveField(np.column_stack([a, w, wavenumber(w, g, depth), b, e]), depth)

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
        """Orbital velocity [m/s] and local acceleration [m/s^2], NED, at a point (z clipped to [0, h])."""
        n, e, z = (float(v) for v in position_ned)
        a, w, k, b, _ = self.components.T
        th = self._theta(t, n, e)
        ch, sh = profiles(k, z, self.depth)
        horiz, vert = a * w * ch, a * w * sh
        c, s = np.cos(th), np.sin(th)
        vel = np.array([np.sum(horiz * c * np.cos(b)), np.sum(horiz * c * np.sin(b)), -np.sum(vert * s)])
        acc = np.array(
            [np.sum(horiz * w * s * np.cos(b)), np.sum(horiz * w * s * np.sin(b)), np.sum(vert * w * c)]
        )
        return vel, acc

    def pressure(self, t: float, position_ned, rho: float, g: float) -> float:
        """Dynamic pressure [Pa] at a point: ``rho g sum a cosh(k (h - z)) / cosh(k h) cos(theta)``."""
        n, e, z = (float(v) for v in position_ned)
        a, _, k, _, _ = self.components.T
        z = min(max(z, 0.0), self.depth)
        if math.isinf(self.depth):
            prof = np.exp(-k * z)
        else:
            prof = (np.exp(-k * z) + np.exp(-k * (2 * self.depth - z))) / (1 + np.exp(-2 * k * self.depth))
        return float(rho * g * np.sum(a * prof * np.cos(self._theta(t, n, e))))

    @property
    def significant_height(self) -> float:
        """4 sqrt(m0), m0 = sum a_i^2 / 2 [m] (for a regular wave: 2 sqrt(2) a, not its height 2 a)."""
        return 4.0 * math.sqrt(0.5 * float(np.sum(self.components[:, 0] ** 2)))


NONE = WaveField(np.zeros((0, 5)))


def regular(
    height: float,
    period: float,
    direction: float = 0.0,
    phase: float = 0.0,
    *,
    g: float,
    depth: float = math.inf,
) -> WaveField:
    """One Airy wave of crest-to-trough ``height`` [m] and ``period`` [s] toward ``direction`` [rad].

    ``depth``: water depth [m] (inf: deep water).
    """
    omega = 2.0 * math.pi / period
    k = float(wavenumber(omega, g, depth))
    return WaveField(np.array([[0.5 * height, omega, k, direction, phase]]), depth)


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


#: Gauss-Legendre nodes per piece of a bin in :func:`bin_energy` (the spectrum is analytic there)
_GAUSS = np.polynomial.legendre.leggauss(24)


def bin_energy(edges: np.ndarray, hs: float, tp: float, spectrum: str, gamma: float = 3.3) -> np.ndarray:
    """The spectrum's integral [m^2] over each bin ``edges[i]..edges[i+1]`` [rad/s].

    Pierson-Moskowitz in closed form, ``Hs^2 / 16 [exp(-5/4 (w/wp)^-4)]`` between the edges;
    JONSWAP by 24-point Gauss-Legendre on each bin, split at the peak frequency (where sigma
    changes), accurate to rounding.
    """
    edges = np.asarray(edges, dtype=float)
    wp = 2.0 * math.pi / tp
    if spectrum == "pierson_moskowitz":
        cdf = hs * hs / 16.0 * np.exp(-1.25 * (edges / wp) ** -4)
        return np.diff(cdf)
    x, wt = _GAUSS
    out = np.zeros(len(edges) - 1)
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        cuts = [lo, wp, hi] if lo < wp < hi else [lo, hi]
        for a, b in zip(cuts[:-1], cuts[1:], strict=False):
            w = 0.5 * (b - a) * x + 0.5 * (a + b)
            out[i] += 0.5 * (b - a) * float(np.dot(wt, spectral_density(w, hs, tp, spectrum, gamma)))
    return out


def band_height(hs: float, tp: float, spectrum: str = "jonswap", gamma: float = 3.3) -> float:
    """4 sqrt(m0) [m] of the spectrum over :data:`BAND`: every irregular sea's significant height.

    Below ``hs`` by the band's truncation: the energy outside 0.5-3 times the peak frequency
    (JONSWAP, gamma 3.3: 0.9962 hs; Pierson-Moskowitz: 0.9923 hs, its tail above 3 wp holding 1.5 %
    of m0).
    """
    wp = 2.0 * math.pi / tp
    m0 = float(np.sum(bin_energy(np.linspace(BAND[0] * wp, BAND[1] * wp, 257), hs, tp, spectrum, gamma)))
    return 4.0 * math.sqrt(m0)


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
    depth: float = math.inf,
) -> WaveField:
    """A long-crested irregular sea: ``components`` waves over :data:`BAND` times the peak frequency.

    Component i carries the energy of its whole equal-width bin, amplitude
    ``sqrt(2 int_bin S(omega) d_omega)`` (:func:`bin_energy`), at a random frequency inside the bin
    (so the sea does not repeat) with a random phase; the same seed gives the same sea, and every
    seed's significant height is :func:`band_height`. ``depth``: water depth [m] (inf: deep water).
    """
    wp = 2.0 * math.pi / tp
    edges = np.linspace(BAND[0] * wp, BAND[1] * wp, components + 1)
    dw = edges[1] - edges[0]
    rng = np.random.default_rng(seed)
    omega = edges[:-1] + dw * rng.uniform(0.0, 1.0, components)
    phase = rng.uniform(0.0, 2.0 * math.pi, components)
    if spectrum not in SPECTRA:
        raise ValueError(f"unknown spectrum {spectrum!r}; choose one of {', '.join(SPECTRA)}")
    amp = np.sqrt(2.0 * bin_energy(edges, hs, tp, spectrum, gamma))
    k = wavenumber(omega, g, depth)
    return WaveField(np.column_stack([amp, omega, k, np.full(components, direction), phase]), depth)
