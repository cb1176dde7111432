"""MuJoCo, the optional dependency: imported here only, when a command or test needs it.

Without it, a command that needs it is one line (``UsageError``) naming the install command;
a model that MuJoCo rejects is the model's error with MuJoCo's own message.

MuJoCo's own warning handler prints and appends to ``MUJOCO_LOG.TXT`` in the working
folder, a file the user did not ask for: ``mujoco()`` installs a handler that drops the
text. The warnings stay counted in ``MjData.warning``, which is how the closed loop reads
them (harness/dynamics/engine.py: an unstable stop)."""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

from sc_teleop.symbolic.errors import UsageError

#: how a user gets MuJoCo (the extra of pyproject.toml; the test extra includes it)
MUJOCO_INSTALL = "pip install 'sc-teleop[mujoco]'"


class MujocoMissing(UsageError):
    """MuJoCo is not installed."""


class MujocoRejects(UsageError):
    """MuJoCo refused a model's MJCF (its message names what)."""


def mujoco() -> ModuleType:
    """The ``mujoco`` module, or ``MujocoMissing`` naming the install command."""
    try:
        mj = importlib.import_module("mujoco")
    except ImportError:
        raise MujocoMissing(f"MuJoCo is not installed: {MUJOCO_INSTALL}") from None
    if mj.get_mju_user_warning() is None:
        mj.set_mju_user_warning(_drop_warning)
    return mj


def _drop_warning(text: str) -> None:
    """MuJoCo's warning text, dropped (module docstring): ``MjData.warning`` counts it."""


def load_mjcf(text: str, name: str) -> Any:
    """``mujoco.MjModel`` of MJCF ``text`` (model ``name``), or ``MujocoRejects`` with
    MuJoCo's message."""
    mj = mujoco()
    try:
        return mj.MjModel.from_xml_string(text)
    except ValueError as e:
        first = " ".join(str(e).split())
        raise MujocoRejects(f"model '{name}': MuJoCo rejects its MJCF: {first}") from None
