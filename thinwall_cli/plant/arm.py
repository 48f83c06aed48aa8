"""Two-mass robot arm with piezo actuator (ch. 2.3, fig 2.4a, (2.13), (2.14)).

m2 (robot frame, displacement x2) sits on the robot's stiffness K3, C3 to ground; the actuator
mass m3 (x3) is joined to m2 by K4, C4 with the actuator force F_a acting between them; the
contact spring K2, C2 with pre-compression α1 joins m3 to the workpiece point x1:

    m3 ẍ3 = F_a − K4(x3 − x2) − C4(ẋ3 − ẋ2) + K2(x1 − x3 + α1) + C2(ẋ1 − ẋ3)     (2.13)
    m2 ẍ2 = −F_a + K4(x3 − x2) + C4(ẋ3 − ẋ2) − K3 x2 − C3 ẋ2                     (2.14)

x1, x2, x3 are measured along the local radial axis at the arm contact, outward positive;
the arm is outside the tube, so the compressed contact spring pushes the wall inward
(−K2 α1 on the workpiece) and the workpiece feels −K2(x1 − x3 + α1) − C2(ẋ1 − ẋ3).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ArmParameters:
    """Masses (kg), stiffnesses (N/m), dampings (N s/m), pre-compression α1 (m)."""

    m2: float
    m3: float
    K2: float
    K3: float
    K4: float
    C2: float
    C3: float
    C4: float
    precompression: float = 0.0
