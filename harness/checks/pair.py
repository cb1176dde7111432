"""The generated C of one model in both precisions through the Python API (harness.clib):
what the checks compare, keyed ``"d"`` and ``"f"`` as the C symbols ``sct_d_``/``sct_f_``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sc_teleop.harness.clib import Library, load_library
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.model import Model

#: the key of each precision
PRECISION = {"d": "double", "f": "float"}


@dataclass(frozen=True)
class LibraryPair:
    """``libs["d"]``, ``libs["f"]``: the double and float library of ``model``."""

    model: Model
    libs: dict[str, Library]

    @classmethod
    def load(cls, model: Model | None = None, generated: str | Path | None = None) -> LibraryPair:
        """Both libraries of ``generated`` (default: the shipped generated/), which must be
        emitted from ``model`` (default: the default model)."""
        m = model if model is not None else load_model()
        return cls(m, {p: load_library(generated, precision, model=m) for p, precision in PRECISION.items()})

    @property
    def n(self) -> int:
        return self.model.n

    def __getitem__(self, prec: str) -> Library:
        return self.libs[prec]
