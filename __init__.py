"""sc-teleop: singularity-consistent teleoperation of redundant free-flying robots.

The package ``sc_teleop`` is this repository: ``sc_teleop.symbolic`` (model file -> CasADi
functions), ``sc_teleop.codegen`` (CasADi functions -> C), the emitted C in ``generated/``,
and ``sc_teleop.harness`` (everything that builds, runs and measures the C). The math it
implements is ``symbolic/MATH.md``.

``load_library()`` builds (or reuses the cached build of) the generated C and returns its
Python API (``harness/clib.py``): ``sc_teleop.load_library().sc_nullspace(quat, phi, S, ell, eps)``.
"""

from sc_teleop.codegen import VERSION as __version__
from sc_teleop.harness.clib import FunctionInfo, Library, load_library  # noqa: E402  (after the version)
from sc_teleop.symbolic.model import Model, ModelError, load_model

__all__ = ["FunctionInfo", "Library", "Model", "ModelError", "__version__", "load_library", "load_model"]
