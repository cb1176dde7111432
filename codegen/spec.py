"""What each generated function takes and returns: one table for the C header, the
harness and the docs (one name means one thing everywhere)."""

from __future__ import annotations

import enum
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

#: accepted | |q|^2 - 1 | of the quaternion input (SCT_QUAT_TOL): within it quat is
#: normalized, beyond it the call returns SCT_E_QUAT; the C text is this literal
QUAT_TOL_C = "1e-5"
QUAT_TOL = float(QUAT_TOL_C)

class Status(enum.IntEnum):
    """The C API's status codes by their C names (Status.SCT_E_SINGULAR == 4): the header's
    #defines and sct_status_string() are written from this one list (``STATUS``)."""

    SCT_OK = 0
    SCT_E_NONFINITE = 1
    SCT_E_QUAT = 2
    SCT_E_PARAM = 3
    SCT_E_SINGULAR = 4
    SCT_E_INDEX = 5
    SCT_E_BATCH = 6

    @property
    def meaning(self) -> str:
        """What the code means, as sct_status_string() answers."""
        return _MEANING[self]


_MEANING = {
    Status.SCT_OK: "success",
    Status.SCT_E_NONFINITE: "an input is NaN or infinite",
    Status.SCT_E_QUAT: "quat is not a unit quaternion (| |q|^2 - 1 | > SCT_QUAT_TOL)",
    Status.SCT_E_PARAM: "param out of range (eps <= 0 for sc_nullspace, lambda == 0 for dls)",
    Status.SCT_E_SINGULAR: "the result is not finite (a non-SC law at a singularity)",
    Status.SCT_E_INDEX: "no function with that index (generic call)",
    Status.SCT_E_BATCH: "batch call: n < 0, a NULL array, or a work buffer smaller than the function's BATCH_WORK",
}
#: (C name, value, meaning) of every status code, in value order
STATUS = tuple((s.name, int(s), s.meaning) for s in Status)

#: the laws that reject a param, the C condition on ``{param}`` (``{lit}``: the literal
#: suffix) under which they answer SCT_E_PARAM, and why: the wrappers and the batch entries (codegen.api,
#: codegen.batch)
PARAM_REJECT = {
    "sc_nullspace": ("!({param} > 0.0{lit})", "eps > 0: sbar <= 1/eps"),
    "dls": ("{param} == 0.0{lit}", "lambda != 0: pivots >= lambda^2"),
}

INPUT_DOC = {
    "quat": ("base attitude, unit quaternion [w, x, y, z], base -> inertial (normalized by the API; "
             "rejected if | |q|^2 - 1 | > SCT_QUAT_TOL)", "-"),
    "phi": ("joint angles phi_1..phi_n", "rad"),
    "S": ("unit command screw [v; w] of the end effector, inertial frame", "m/s, rad/s"),
    "ell": ("command magnitude l (xdot = l S)", "-"),
    "param": ("eps > 0 for sc_nullspace (clamp of c^T c), lambda != 0 for dls (damping), unused otherwise", "-"),
}

OUTPUT_DOC = {
    "p_e": ("end-effector point relative to the base centroid, inertial frame", "m"),
    "R_e": ("end-effector attitude (end effector -> inertial), 3x3 row-major", "-"),
    "p_j": ("joint points p_1..p_n relative to the base centroid, inertial frame, 3xn row-major "
            "(column i = joint i)", "m"),
    "r_0g": ("system centroid relative to the base centroid, inertial frame", "m"),
    "H_b": ("base inertia matrix of eq. (1), 6x6 row-major, momentum [P; L_0] about the base centroid", "kg, kg m, kg m^2"),
    "H_bphi": ("inertia coupling matrix of eq. (1), 6xn row-major", "kg m, kg m^2"),
    "Ht_w": ("composite inertia about the system centroid, eq. (2), 3x3 row-major", "kg m^2"),
    "Ht_wphi": ("coupling momentum matrix of eq. (2), 3xn row-major", "kg m^2"),
    "J": ("generalized Jacobian J_GJ, 6xn row-major, rows [v_e; w_e], inertial frame", "m, -"),
    "det_A": ("det(A), A = J J^T (Cauchy-Binet: sum of squared 6x6 minors of J)", "-"),
    "adj_A": ("adj(A), 6x6 row-major (symmetric positive semidefinite)", "-"),
    "n_cof": ("cofactor null-space vector, n_k = (-1)^(k+1) det(J without column k)", "-"),
    "c": ("c = Ht_wphi n, inertial frame (algorithmic singularity at c = 0)", "kg m^2"),
    "cTc": ("c^T c, the algorithmic singularity measure", "kg^2 m^4"),
    "phidot": ("joint rates", "rad/s"),
    "w0": ("base angular velocity the joint motion causes (zero momentum), inertial frame", "rad/s"),
}

FUNCTION_DOC = {
    "kinematics": "Forward kinematics (symbolic/MATH.md section 1).",
    "joint_positions": "Joint points p_1..p_n, the arm's polyline with kinematics' p_e (symbolic/MATH.md section 1).",
    "momentum": "Momentum matrices H_b, H_bphi (eq. 1) and Ht_w, Ht_wphi (eq. 2).",
    "gjacobian": "Generalized Jacobian J = J_m - J_b H_b^-1 H_bphi (symbolic/MATH.md section 3).",
    "closed_forms": "det(A), adj(A), n, c, c^T c for A = J J^T (symbolic/MATH.md section 4); never divides.",
    "pinv": "phidot = J^T A^-1 (l S) (eqs. 6, 10). Status SCT_E_SINGULAR (and zero outputs) where the result is not finite.",
    "nullspace": "phidot = (E - n c^T Ht_wphi/(c^T c)) J^T A^-1 (l S) (eqs. 9, 11). SCT_E_SINGULAR where not finite.",
    "sc_pinv": "SC pseudoinverse, phidot = l J^T adj(A) S (eq. 14). Never divides.",
    "sc_nullspace": "SC null-space law, phidot = l (E - sbar n c^T Ht_wphi) J^T adj(A) S, sbar = 1/max(c^T c, eps) (eq. 13).",
    "dls": "Damped least squares, phidot = J^T (A + lambda^2 E)^-1 (l S) (refs [8, 9]).",
}


def _consecutive(sizes: Iterable[tuple[str, int]]) -> tuple[tuple[str, slice], ...]:
    out, off = [], 0
    for name, size in sizes:
        out.append((name, slice(off, off + size)))
        off += size
    return tuple(out)


@dataclass(frozen=True)
class FunctionSpec:
    """One generated function: input sizes and output shapes, in declared order."""

    name: str
    inputs: tuple[tuple[str, int], ...]
    outputs: tuple[tuple[str, int, int], ...]   # name, rows, cols (row-major in C)

    @property
    def in_total(self) -> int:
        return sum(s for _, s in self.inputs)

    @property
    def out_total(self) -> int:
        return sum(r * c for _, r, c in self.outputs)

    @property
    def in_slices(self) -> tuple[tuple[str, slice], ...]:
        """(name, its entries) of each input in the inputs concatenated in declared order (the
        per-call argument block, a row of a batch): the one place the offsets are made."""
        return _consecutive((name, size) for name, size in self.inputs)

    def split_inputs(self, rows: Any) -> list[tuple[str, Any]]:
        """(name, its part) of each input of ``rows`` (..., in_total), the inputs concatenated
        in declared order: rows[..., entries], a size-1 input as rows[..., entry] (a number
        per row, as the API and the reference take a scalar)."""
        return [(name, rows[..., c.start] if c.stop - c.start == 1 else rows[..., c]) for name, c in self.in_slices]

    @property
    def out_slices(self) -> tuple[tuple[str, slice], ...]:
        """(name, its entries) of each output in the outputs concatenated in declared order
        (row-major rows x cols each)."""
        return _consecutive((name, r * c) for name, r, c in self.outputs)

    @property
    def is_law(self) -> bool:
        return len(self.inputs) == 5
