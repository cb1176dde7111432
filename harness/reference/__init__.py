"""Independent numpy reference implementation of the sc-teleop mathematics.

Normative equations: symbolic/MATH.md; paper: Nenchev & Yoshida,
"Singularity-consistent teleoperation techniques for redundant free-flying robots".
Derived independently of the CasADi version in symbolic/ so that agreement between
the two means something.

Models are plain dicts in SpaceDyn notation (see harness/reference/_model.py);
quat = [w, x, y, z], base -> inertial; positions are relative to the base centroid.
"""

from .closed_forms import adjugate, closed_forms, cofactor_null_vector
from .jacobian import gjacobian
from .kinematics import body_frames, joint_positions, kinematics, quat_to_R, skew
from .laws import LAWS, dls, nullspace, pinv, sc_nullspace, sc_pinv
from .momentum import body_velocity_maps, momentum

__all__ = [
    "kinematics",
    "joint_positions",
    "body_frames",
    "momentum",
    "body_velocity_maps",
    "gjacobian",
    "closed_forms",
    "adjugate",
    "cofactor_null_vector",
    "pinv",
    "nullspace",
    "sc_pinv",
    "sc_nullspace",
    "dls",
    "LAWS",
    "quat_to_R",
    "skew",
]
