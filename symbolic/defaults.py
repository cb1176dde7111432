"""The values every consumer takes unless told otherwise, defined once: the Python
simulator (harness/paper/simulate.py), the C operator loop (teleop_loop, through the
generated header) and the console (through its model data).

The paper's SIMULATION STUDY integrates the zero-momentum motion with a fixed step and
commands xdot = l S with l = 3; the parameter each law takes by default is
symbolic/laws.py ``LAW_PARAM``, the default start pose is the model's
(``Model.phi_start``, symbolic/model.py)."""

from __future__ import annotations

#: the control period of an operator loop and the simulator's RK4 step dt [s]
#: (the generated header's SCT_DT_DEFAULT)
DEFAULT_DT = 0.01
#: the paper's command magnitude l of xdot = l S (SCT_ELL_PAPER)
ELL_PAPER = 3.0
