"""Segment parameters from stature, mass and sex (de Leva 1996, Table 4).

Values below are facts from de Leva P. (1996) "Adjustments to Zatsiorsky–Seluyanov's
segment inertia parameters", J Biomech 29(9):1223–1230, Table 4: mass as a fraction
of body mass, centre of mass as a fraction of the segment length from the proximal
(origin) landmark, radii of gyration as fractions of the segment length about the
sagittal (antero-posterior), transverse (medio-lateral) and longitudinal axes, and
the mean segment lengths of the reference subjects.

Widths and heights that de Leva does not give come from the stature proportions of
Drillis & Contini (1966) as reproduced in Winter, "Biomechanics and Motor Control of
Human Movement" (4th ed., 2009), Fig. 4.1.
"""

from __future__ import annotations

from dataclasses import dataclass

SEXES = ("male", "female")

# segment: (length_m, mass_fraction, com_fraction, r_sag, r_trans, r_long)
_DELEVA = {
    "male": {
        "head": (0.2033, 0.0694, 0.5976, 0.362, 0.376, 0.312),  # vertex → mid-gonion
        "head_neck": (0.2429, 0.0694, 0.5002, 0.303, 0.315, 0.261),  # vertex → C7
        "upper_trunk": (0.1707, 0.1596, 0.2999, 0.716, 0.454, 0.659),  # suprasternale → xiphoid
        "mid_trunk": (0.2155, 0.1633, 0.4502, 0.482, 0.383, 0.468),  # xiphoid → omphalion
        "lower_trunk": (0.1457, 0.1117, 0.6115, 0.615, 0.551, 0.587),  # omphalion → mid-hip JC
        "upper_arm": (0.2817, 0.0271, 0.5772, 0.285, 0.269, 0.158),
        "forearm": (0.2689, 0.0162, 0.4574, 0.276, 0.265, 0.121),
        "hand": (0.0862, 0.0061, 0.7900, 0.628, 0.513, 0.401),  # wrist JC → 3rd metacarpale
        "thigh": (0.4222, 0.1416, 0.4095, 0.329, 0.329, 0.149),
        "shank": (0.4340, 0.0433, 0.4459, 0.255, 0.249, 0.103),  # knee JC → lateral malleolus
        "foot": (0.2581, 0.0137, 0.4415, 0.257, 0.245, 0.124),  # heel → toe tip
    },
    "female": {
        "head": (0.2002, 0.0668, 0.5894, 0.330, 0.359, 0.318),
        "head_neck": (0.2437, 0.0668, 0.4841, 0.271, 0.295, 0.261),
        "upper_trunk": (0.1425, 0.1545, 0.2077, 0.746, 0.502, 0.718),
        "mid_trunk": (0.2053, 0.1465, 0.4512, 0.433, 0.354, 0.415),
        "lower_trunk": (0.1815, 0.1247, 0.4920, 0.433, 0.402, 0.444),
        "upper_arm": (0.2751, 0.0255, 0.5754, 0.278, 0.260, 0.148),
        "forearm": (0.2643, 0.0138, 0.4559, 0.261, 0.257, 0.094),
        "hand": (0.0780, 0.0056, 0.7474, 0.531, 0.454, 0.335),
        "thigh": (0.3685, 0.1478, 0.3612, 0.369, 0.364, 0.162),
        "shank": (0.4323, 0.0481, 0.4416, 0.271, 0.267, 0.093),
        "foot": (0.2283, 0.0129, 0.4014, 0.299, 0.279, 0.139),
    },
}
REFERENCE_STATURE = {"male": 1.741, "female": 1.735}  # m, de Leva's reference subjects

# Drillis & Contini (1966) proportions of stature H.
ANKLE_HEIGHT = 0.039  # lateral malleolus above the floor
HIP_WIDTH = 0.191  # hip breadth; the hip joint centres are half of it apart (a modelling choice)
SHOULDER_WIDTH = 0.259  # biacromial breadth
FOOT_WIDTH = 0.055

SOURCES = (
    "Segment masses, centres of mass, radii of gyration and lengths: de Leva P. (1996) "
    "J Biomech 29(9):1223-1230, Table 4, scaled to stature; the vertical chain is "
    "stretched uniformly so that the vertex lies at the stature.",
    "Ankle height, hip, shoulder and foot breadths as fractions of stature: Drillis R. & "
    "Contini R. (1966), as reproduced in Winter D.A., Biomechanics and Motor Control of "
    "Human Movement, 4th ed. (2009), Fig. 4.1.",
)


@dataclass(frozen=True)
class SegmentData:
    """One segment scaled to a subject: length (m), mass (kg), COM fraction, radii (fractions)."""

    length: float
    mass: float
    com: float
    r_sag: float
    r_trans: float
    r_long: float

    def inertia_diagonal(self) -> tuple[float, float, float]:
        """Principal moments (kg·m²) about the sagittal, transverse, longitudinal axes."""
        return tuple(self.mass * (r * self.length) ** 2 for r in (self.r_sag, self.r_trans, self.r_long))


def segments(stature: float, mass: float, sex: str) -> dict[str, SegmentData]:
    """de Leva's segments scaled to a subject; lengths in proportion to stature."""
    table = _DELEVA[sex]
    k = stature / REFERENCE_STATURE[sex]
    return {
        name: SegmentData(length * k, frac * mass, com, rs, rt, rl)
        for name, (length, frac, com, rs, rt, rl) in table.items()
    }
