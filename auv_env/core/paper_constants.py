"""The paper's constants: numbers of Chen et al. (2016), not of the vehicle's model files.

The paper (Chen et al., "Adaptive Terminal Sliding Mode NDO-Based Control of Underactuated AUV in
Vertical Plane", 2016) designs its controller on a reduced model of the vertical plane (its eq. (2))
at a constant surge speed; that speed is a condition of the paper's experiment, not a number of
the REMUS 100 (the vehicle's own trim speed, sqrt(X_prop / |X_u|u||) = 1.5436 m/s, is read from
``models/remus100/remus100.xml``). Both packages (``auv_env`` and ``controllers``) and the scenario
defaults read it from here.
"""

from __future__ import annotations

#: the paper's constant surge speed U_c of the reduced model [m/s] (Section 4, Case 1: "The surge
#: velocity u holds constant with U_c = 1.54 m/s"); the default of ``plant.surge_speed`` and of the
#: controllers' ``U_c`` setting
U_C = 1.54

__all__ = ["U_C"]
