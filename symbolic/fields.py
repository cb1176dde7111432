"""The model file's vocabulary and its value checks: the fields of each section (with
their SpaceDyn symbols), the errors, and the reader that turns TOML values into checked
numbers, vectors, masses and inertias. Shared by the TOML loader (model.py) and the URDF
importer (urdf.py)."""

from __future__ import annotations

import json
import math
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import UsageError

#: the shipped model files (package data) and the default one, the paper's arm
MODELS = Path(str(resources.files("sc_teleop"))).resolve() / "models"
DEFAULT_MODEL = MODELS / "rrc7.toml"

#: Minimum joint count: a 6-D end-effector task needs at least 6 joints.
MIN_JOINTS = 6

#: the start angle [rad] of a joint without an angle range when the file gives no start
START_WITHOUT_RANGE = 0.5

# section -> {key: (SpaceDyn symbol, meaning, required)}
FIELDS: dict[str, dict[str, tuple[str, str, bool]]] = {
    "model": {
        "name": ("", "model name", True),
        "description": ("", "free text", False),
    },
    "provenance": {
        "source": ("", "where the numbers come from", False),
        "reconstructed": ("", "fields that are reconstructions, not given by the source", False),
        "assumed": ("", "fields whose values are assumed (neither given by the source nor reconstructed)", False),
        "source_sha256": ("", "sha256 of the source file (written by import-urdf)", False),
        "command": ("", "the command that wrote this file (import-urdf)", False),
    },
    "urdf": {
        "file": ("", "URDF of the arm, path relative to this TOML file (replaces links, end_effector, c0)", True),
        "tip": ("", "URDF link whose frame origin is the end-effector point (default: the movable tree's leaf)", False),
        "freeze": ("", "URDF joints treated as fixed at position 0", False),
        "mount": ("", "URDF root link frame origin relative to the satellite centroid, base frame [m] "
                      "(default: the default model's c0)", False),
    },
    "base": {
        "mass": ("m0", "base mass [kg]", True),
        "inertia": ("I0", "base inertia about its centroid, base frame [kg m^2]", True),
        "centroid_to_joint1": ("c0", "base centroid -> joint 1, base frame [m]", True),
    },
    "links": {
        "mass": ("m(i)", "link mass [kg]", True),
        "inertia": ("I(:,:,i)", "link inertia about its centroid, link frame [kg m^2]", True),
        "centroid_to_joint": ("cc(:,i,i)", "centroid of link i -> joint i, link frame [m]", True),
        "centroid_to_next_joint": ("cc(:,i,i+1)", "centroid of link i -> joint i+1 [m]", False),
        "joint_rpy": ("Qi(:,i)", "roll-pitch-yaw of frame i in frame i-1 at phi_i = 0 [rad]", True),
        "joint_type": ("J_type(i)", '"revolute" (about the link z axis)', True),
        "rate_limit": ("phidot_max(i)", "largest |phidot_i| the joint allows, > 0 [rad/s] (default: none)", False),
        "effort_limit": ("tau_max(i)", "largest |joint torque| the joint's actuator gives, > 0 [N m] "
                                       "(default: none)", False),
        "angle_range": ("[phi_min(i), phi_max(i)]", "range of phi_i, lower < upper [rad] (default: none)", False),
        "start": ("phi_start(i)", "start angle of joint i, inside angle_range [rad] (default: the range's "
                                  f"midpoint, {START_WITHOUT_RANGE} without a range)", False),
    },
    "end_effector": {
        "centroid_to_point": ("ce", "centroid of link n -> end-effector point, link-n frame [m]", True),
        "point_rpy": ("Qe", "roll-pitch-yaw of the end-effector frame in link n [rad]", False),
    },
}

class ModelError(UsageError, ValueError):
    """A model file is unreadable or invalid; ``str()`` is one line naming file and field."""

    def __init__(self, path: str | Path, field: str, message: str):
        self.path = str(path)
        self.field = field
        self.reason = message
        super().__init__(f"{self.path}: {field}: {message}")


# ---------------------------------------------------------------------------- parsing

_ANGLE = re.compile(
    r"^\s*(?P<sign>[+-])?\s*(?:(?P<k>\d+(?:\.\d*)?)\s*\*\s*)?pi\s*(?:/\s*(?P<d>\d+(?:\.\d*)?))?\s*$"
)


def frozen(a: ArrayLike) -> NDArray[np.float64]:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


class Reader:
    """Checked values of one file (or command line); errors name ``path`` and the field."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, field: str, message: str) -> ModelError:
        return ModelError(self.path, field, message)

    def number(self, value: object, field: str, angle: bool = False) -> float:
        if isinstance(value, bool):
            raise self.fail(field, f"expected a number, got boolean {value!r}")
        if isinstance(value, (int, float)):
            try:
                x = float(value)
            except OverflowError:        # TOML integers have no size limit
                raise self.fail(field, f"number too large: {str(value)[:20]}...") from None
        elif angle and isinstance(value, str):
            m = _ANGLE.match(value)
            if not m:
                raise self.fail(field, f"cannot read angle {value!r} (use a number or e.g. \"-pi/2\")")
            if m["d"] is not None and float(m["d"]) == 0.0:
                raise self.fail(field, f"division by zero in angle {value!r}")
            x = math.pi * float(m["k"] or 1.0) / float(m["d"] or 1.0)
            x = -x if m["sign"] == "-" else x
        else:
            raise self.fail(field, f"expected a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(x):
            raise self.fail(field, f"must be finite, got {x!r}")
        return x

    def vector(self, value: object, field: str, length: int = 3, angle: bool = False) -> np.ndarray:
        if not isinstance(value, list):
            raise self.fail(field, f"expected a list of {length} numbers, got {type(value).__name__}")
        if len(value) != length:
            raise self.fail(field, f"expected {length} numbers, got {len(value)}")
        return frozen([self.number(v, f"{field}[{k}]", angle) for k, v in enumerate(value)])

    def mass(self, value: object, field: str) -> float:
        x = self.number(value, field)
        if x <= 0.0:
            raise self.fail(field, f"mass must be positive, got {x!r}")
        return x

    def inertia(self, value: object, field: str) -> np.ndarray:
        """Diagonal [Ixx, Iyy, Izz] or full 3x3; symmetric, positive definite, physical."""
        if isinstance(value, list) and len(value) == 3 and all(isinstance(r, list) for r in value):
            rows = [self.vector(r, f"{field}[{k}]") for k, r in enumerate(value)]
            I = np.array(rows)
        elif isinstance(value, list) and len(value) == 3:
            I = np.diag(self.vector(value, field))
        else:
            raise self.fail(field, "expected [Ixx, Iyy, Izz] or a 3x3 list of lists")
        scale = max(np.abs(I).max(), 1e-300)
        if np.abs(I - I.T).max() > 1e-12 * scale:
            raise self.fail(field, "inertia must be symmetric")
        lam = np.linalg.eigvalsh(I)
        if lam[0] <= 0.0:
            raise self.fail(field, f"inertia must be positive definite (eigenvalues {lam.tolist()})")
        # A rigid body's principal moments obey the triangle inequality.
        if lam[2] > lam[0] + lam[1] + 1e-9 * scale:
            raise self.fail(
                field, f"principal moments {lam.tolist()} violate the triangle inequality (not a rigid body)"
            )
        return frozen(I)

    def rate_limit(self, value: object, field: str) -> float:
        """phidot_max_i: a positive finite joint rate [rad/s]."""
        return self._positive(value, field, "rate limit")

    def effort_limit(self, value: object, field: str) -> float:
        """tau_max_i: a positive finite joint torque [N m]."""
        return self._positive(value, field, "effort limit")

    def _positive(self, value: object, field: str, what: str) -> float:
        x = self.number(value, field)
        if x <= 0.0:
            raise self.fail(field, f"{what} must be positive, got {x!r}")
        return x

    def angle_range(self, value: object, field: str) -> tuple[float, float]:
        """[phi_min_i, phi_max_i]: two finite angles (numbers or strings like "-pi/2"),
        lower < upper [rad]."""
        if not isinstance(value, list):
            raise self.fail(field, f"expected a list [lower, upper], got {type(value).__name__}")
        if len(value) != 2:
            raise self.fail(field, f"expected 2 numbers [lower, upper], got {len(value)}")
        lo, hi = (self.number(v, f"{field}[{k}]", angle=True) for k, v in enumerate(value))
        if not lo < hi:
            raise self.fail(field, f"lower must be below upper, got [{lo!r}, {hi!r}]")
        return lo, hi

    def start(self, value: object, field: str, lo: float, hi: float) -> float:
        """phi_start_i: a finite angle (a number or a string like "-pi/2") inside the
        joint's range [lo, hi] [rad]."""
        x = self.number(value, field, angle=True)
        if not lo <= x <= hi:
            raise self.fail(field, f"start angle {x!r} is outside the joint's range [{lo!r}, {hi!r}]")
        return x

    def table(self, doc: dict[str, Any], section: str, field: str) -> dict[str, Any]:
        if section not in doc:
            raise self.fail(field, "missing section")
        t = doc[section]
        if not isinstance(t, dict):
            raise self.fail(field, f"expected a table, got {type(t).__name__}")
        return t

    def check_keys(self, t: dict[str, Any], section: str, field: str) -> None:
        spec = FIELDS[section]
        for key in t:
            if key not in spec:
                shown = key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)
                raise self.fail(f"{field}.{shown}", f"unknown key (allowed: {', '.join(spec)})")
        for key, (_, _, required) in spec.items():
            if required and key not in t:
                raise self.fail(f"{field}.{key}", "missing required field")




def default_mount() -> np.ndarray:
    """c0 of the default model: where an imported arm's root link sits on the base."""
    doc = tomllib.loads(DEFAULT_MODEL.read_text(encoding="utf-8"))
    return Reader(DEFAULT_MODEL).vector(doc["base"]["centroid_to_joint1"], "base.centroid_to_joint1")
