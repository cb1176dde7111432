"""C code generation from the symbolic functions (SymForce-style: math, emitter, emitted files)."""

VERSION = "0.1.0"

#: CasADi releases (major.minor) whose emitted C text the emitter's post-processing
#: (codegen.emit.postprocess, codegen.schedule) is tested with; pyproject.toml's casadi bound
#: admits exactly these (tests/test_codegen_casadi.py holds the two together)
CASADI_TESTED = ("3.8",)
