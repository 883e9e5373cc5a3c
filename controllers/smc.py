"""The paper's "traditional" sliding mode controller (Case 2): eq. (19) with m_1 = m_2 = 0, W_sigma = 1.

Implemented as a configuration of the ``atsmc_ndo`` core (:mod:`controllers.atsmc_ndo`). With
m_1 = m_2 = 0 the terminal surface reduces to sigma = S3, and with W_sigma = 1 the switching term is
the constant-gain ``L_weight sign(S3)``. Everything else eq. (19) contains stays as in ``atsmc_ndo``:
the NDO estimate D2_hat, the adaptive D1_hat and Psi_hat and the integral Omega_1 (the paper
names only the two substitutions; we read the rest of eq. (19) literally).
"""

from __future__ import annotations

import dataclasses

from controllers.atsmc_ndo import AtsmcNdo, AtsmcNdoBatch, SlidingGains, SlidingSettings, sliding_gains
from controllers.base import ControllerSettings


@dataclasses.dataclass(frozen=True)
class SmcSettings(SlidingSettings):
    """Settings of ``smc``: those of ``atsmc_ndo`` without m1, m2, r1, r2, L_W and K_sigma.

    Attributes:
        sample_time: controller sample time [s].
        U_c: the constant surge speed the model assumes [m/s].
        h1: NDO gain on depth [rad/(m s^2)] (> 0).
        h2: NDO gain on pitch [1/s^2] (> 0).
        h3: NDO gain on pitch rate [1/s] (> 0).
        k1: depth surface gain [1/s] (> 0).
        k2: pitch surface gain [1/s] (> 0).
        eps1: adaptation gain of D1_hat [1/s^2] (> 0).
        eps2: adaptation gain of Psi_hat [1/s^2] (> 0).
        L_weight: switching gain on sign(sigma) [rad/s^2] (> 0); delta_s jumps by 2 L_weight / |M_3|.
        K_Omega1: gain of the depth-error integral [1/s^2] (>= 0).
        alpha_derivatives: ``"analytic"`` or ``"filter"``.
        depth_rate: ``"model"`` or ``"measured"``.
        filter_omega: command-filter natural frequency [rad/s].
        filter_zeta: command-filter damping ratio.
        delta_max: limit on the stern-plane command [rad] (default inf).

    """


class Smc(AtsmcNdo):
    """Traditional SMC: ``atsmc_ndo`` with m_1 = m_2 = 0 and W_sigma = 1 (the paper's Case 2)."""

    name = "smc"
    settings_class = SmcSettings
    #: vectorized by the ``atsmc_ndo`` batch class (W_sigma = 1, m_1 = m_2 = 0 come from the gains)
    batch_class = AtsmcNdoBatch

    @staticmethod
    def _gains(s: ControllerSettings) -> SlidingGains:
        assert isinstance(s, SmcSettings)
        # m_1 = m_2 = 0 and W_sigma = 1 (r1, r2, L_W and K_sigma then play no part)
        return sliding_gains(s, m1=0.0, m2=0.0, r1=1.0, r2=0.5, L_W=-1.0, K_sigma=0.0, adaptive_w=False)
