"""Constants of the rearrangement scene (paper, Section "Experimental Results": one Panda arm,
four tables around it, blocks and taller blockers).

One home for the numbers that the scene, the streams, the problem documents, the generators and
the replay validator all share: the four tables around the Franka Panda, the block and blocker
sizes, the nominal arm posture and the Panda's joint limits (from ``pybullet_data``'s panda.urdf).
"""

from __future__ import annotations

import math

TABLE_NAMES: tuple[str, ...] = ("red", "blue", "green", "purple")
TABLE_CENTERS: dict[str, tuple[float, float]] = {
    "red": (0.6, 0.0),
    "blue": (-0.6, 0.0),
    "green": (0.0, 0.6),
    "purple": (0.0, -0.6),
}
# green and purple are turned 90 degrees about z
TABLE_YAWS: dict[str, float] = {
    "red": 0.0,
    "blue": 0.0,
    "green": math.pi / 2,
    "purple": math.pi / 2,
}
TABLE_SIZE: tuple[float, float] = (0.40, 0.75)  # top surface, in the table's own frame (x, y)
TABLE_THICKNESS: float = 0.025
TABLE_TOP_Z: float = 0.325

BLOCK_SIZE: tuple[float, float, float] = (0.045, 0.045, 0.045)
BLOCKER_SIZE: tuple[float, float, float] = (0.045, 0.045, 0.10)

# Poisson-disc spacing of initial placements: a block's footprint diagonal, so any two yaws are
# free of each other (0.045 * sqrt(2) = 0.0636), rounded up.
MIN_SPACING: float = 0.065
REACH_LIMIT: float = (
    0.7  # horizontal distance from the arm base beyond which placements are rejected
)

NOMINAL_CONF: tuple[float, ...] = (0.0, 0.55, 0.0, -1.45, 0.0, 1.58, 0.0)  # IK rest posture
# The arm's default start configuration: the Panda's "ready" pose, hand above the floor between
# the tables.  (NOMINAL_CONF itself puts the fingers 8 cm into the red table, so it is the IK rest
# posture only, not a valid start.)
START_CONF: tuple[float, ...] = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
JOINT_LOWER: tuple[float, ...] = (-2.9671, -1.8326, -2.9671, -3.1416, -2.9671, -0.0873, -2.9671)
JOINT_UPPER: tuple[float, ...] = (2.9671, 1.8326, 2.9671, 0.0, 2.9671, 3.8223, 2.9671)

PANDA_URDF: str = "franka_panda/panda.urdf"  # relative to pybullet_data.getDataPath()
ARM_JOINTS: tuple[int, ...] = (0, 1, 2, 3, 4, 5, 6)
FINGER_JOINTS: tuple[int, ...] = (9, 10)
HAND_LINK: int = 8
GRASP_TARGET_LINK: int = 11  # panda_grasptarget, 0.105 m below the hand
FINGER_OPEN: float = 0.04  # per finger, metres

GRASP_BACKOFF: float = 0.07  # pre-grasp back-off along the approach axis (shrinks by 0.01)
GRASP_BACKOFF_STEP: float = 0.01
