"""sc-teleop: singularity-consistent teleoperation of redundant free-flying robots.

The package ``sc_teleop`` is this repository: ``sc_teleop.symbolic`` (model file -> CasADi
functions), ``sc_teleop.codegen`` (CasADi functions -> C), the emitted C in ``generated/``,
and ``sc_teleop.harness`` (everything that builds, runs and measures the C). The math it
implements is ``symbolic/MATH.md``.
"""

from sc_teleop.codegen import VERSION as __version__
from sc_teleop.symbolic.model import Model, ModelError, load_model

__all__ = ["Model", "ModelError", "__version__", "load_model"]
