"""sc-teleop: singularity-consistent teleoperation of redundant free-flying robots.

The package ``sc_teleop`` is this repository: ``sc_teleop.symbolic`` (model file -> CasADi
functions), ``sc_teleop.codegen`` (CasADi functions -> C), the emitted C in ``generated/``,
and ``sc_teleop.harness`` (everything that builds, runs and measures the C). The math it
implements is ``symbolic/MATH.md``.

``load_library()`` builds (or reuses the cached build of) the generated C and returns its
Python API (``harness/clib.py``): ``sc_teleop.load_library().sc_nullspace(quat, phi, S, ell, eps)``.
The C library API is imported on first use (PEP 562 ``__getattr__``), so that
``import sc_teleop.symbolic`` loads nothing of the harness.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from sc_teleop.codegen import VERSION as __version__
from sc_teleop.codegen.spec import Status
from sc_teleop.symbolic.fields import ModelError
from sc_teleop.symbolic.model import Model, load_model

if TYPE_CHECKING:
    from sc_teleop.harness.clib import FunctionInfo, Library, load_library

#: the names of the C library API (harness/clib.py), loaded when first asked for
_CLIB = ("FunctionInfo", "Library", "load_library")

__all__ = ["FunctionInfo", "Library", "Model", "ModelError", "Status", "__version__", "load_library", "load_model"]


def __getattr__(name: str) -> Any:
    if name in _CLIB:
        value = getattr(importlib.import_module("sc_teleop.harness.clib"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'sc_teleop' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_CLIB))
