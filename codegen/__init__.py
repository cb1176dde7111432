"""C code generation from the symbolic functions (SymForce-style: math, emitter, emitted files)."""

VERSION = "0.1.0"
