"""Parameters of one DSO-VSA, in SI units, defaults from the paper's prototype.

Source for every default: Zhang, Shi, Li, Chen, Yan, Song, "DSO-VSA: a Variable Stiffness
Actuator with Decoupled Stiffness and Output Characteristics for Rehabilitation Robotics"
(preprint), as restated in ``shared/reference/dso-vsa-model.md`` (sections 1-3 and 5, Table I).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from exo_vsa.exceptions import ParameterError

#: Relative tolerance on ``stroke == 2 * internal_gear_radius`` (Cardan pair).
STROKE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class DSOVSAParams:
    """Geometry, springs and ratings of one DSO-VSA (SI units).

    Attributes:
        ring_radius: Ring gear pitch radius R [m] (internal teeth). Paper: 36 mm.
        sun_radius: Sun gear pitch radius r [m]. Paper: 18 mm.
        ratio_ring: Total ratio n1 from motor M1 to the ring gear [-]; negative because an
            external driving gear meshes the ring's outer teeth. Paper: -100.
        ratio_sun: Total ratio n2 from motor M2 to the sun gear [-]. Paper: 50.
        internal_gear_radius: Pitch radius R0 [m] of the VSM internal gear; the pivot gear has
            half of it (Cardan pair), so the pivot travels a straight stroke of 2*R0. Paper: 30 mm.
        stroke: Total pivot stroke l_t [m] along the lever (A: zero stiffness, B: rigid).
            Must equal 2*internal_gear_radius. Paper: 60 mm.
        output_radius: Output gear-shaft pitch radius r_tau [m] driving the rack. Paper: 15 mm.
        spring_constant: Stiffness k_s of each compression spring [N/m]. Paper: 81.7 N/mm.
        spring_max_compression: Spring travel h_s,max [m]. Paper: 6 mm.
        max_deflection_mech: Mechanical deflection stop theta_mech [rad], in (0, pi/2).
            Paper: 30 deg.
        nominal_torque: Continuous output torque of the motors through the gears [N·m].
            Paper Table I: 55.7 N·m.
        nominal_speed: Output speed at constant stiffness with the motors at rated speed
            [rad/s]. Paper Table I: 43 rpm.
        stiffness_variation_time: 90 % rise time of the 0 -> 60 mm pivot step [s] (the figure
            the paper's stiffness-regulation experiment reports). Paper Table I: 0.82 s.
        encoder_resolution: Motor-side encoder resolution [rad/pulse]. Paper: 0.088 deg.
    """

    ring_radius: float = 0.036
    sun_radius: float = 0.018
    ratio_ring: float = -100.0
    ratio_sun: float = 50.0
    internal_gear_radius: float = 0.030
    stroke: float = 0.060
    output_radius: float = 0.015
    spring_constant: float = 81.7e3
    spring_max_compression: float = 0.006
    max_deflection_mech: float = math.radians(30.0)
    nominal_torque: float = 55.7
    nominal_speed: float = 43.0 * 2.0 * math.pi / 60.0
    stiffness_variation_time: float = 0.82
    encoder_resolution: float = math.radians(0.088)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f.name, value, "a finite real number")
            if not math.isfinite(value):
                raise ParameterError(f.name, value, "a finite real number")
            if f.name in ("ratio_ring", "ratio_sun"):
                if value == 0.0:
                    raise ParameterError(f.name, value, "a non-zero gear ratio")
                continue
            if f.name == "max_deflection_mech":
                if not 0.0 < value < math.pi / 2:
                    raise ParameterError(f.name, value, "a value in (0, pi/2) rad")
                continue
            if value <= 0.0:
                raise ParameterError(f.name, value, "a value > 0")
        expected = 2.0 * self.internal_gear_radius
        if abs(self.stroke - expected) > STROKE_TOLERANCE * expected:
            raise ParameterError(
                "stroke",
                self.stroke,
                f"2 * internal_gear_radius = {expected!r} m",
                "the Cardan pair's pivot travels the internal gear's diameter",
            )

    @property
    def alpha(self) -> float:
        """Planetary weight alpha = R / (R + r) [-] (2/3 for the prototype)."""
        return self.ring_radius / (self.ring_radius + self.sun_radius)

    @property
    def lever_gain(self) -> float:
        """r_tau^2 * k_s [N·m/rad]: the stiffness at mid stroke (l_s = l_t/2)."""
        return self.output_radius**2 * self.spring_constant
