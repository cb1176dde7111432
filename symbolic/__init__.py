"""Symbolic core: model file -> CasADi SX kinematics, momentum, generalized Jacobian,
closed forms and the five velocity laws (symbolic/MATH.md)."""

from .functions import Builder, UnsupportedForModel, build_functions
from .laws import LAW_NAMES, NULLSPACE_LAWS
from .model import DEFAULT_MODEL, Model, ModelError, load_model

__all__ = [
    "Builder",
    "DEFAULT_MODEL",
    "LAW_NAMES",
    "Model",
    "ModelError",
    "NULLSPACE_LAWS",
    "UnsupportedForModel",
    "build_functions",
    "load_model",
]
