"""C code generation from the symbolic functions (SymForce-style: math, emitter, emitted files)."""

import casadi as _casadi

VERSION = "0.1.0"

#: CasADi releases (major.minor) whose emitted C text the emitter's post-processing
#: (codegen.emit.postprocess, codegen.schedule) is tested with; pyproject.toml's casadi bound
#: admits exactly these (tests/test_codegen_casadi.py holds the two together)
CASADI_TESTED = ("3.8",)


def casadi_version() -> str:
    """The installed CasADi release, read when asked (its stubs do not declare
    ``__version__``)."""
    return str(vars(_casadi)["__version__"])
