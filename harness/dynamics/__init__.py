"""Real dynamics: the model as MJCF for MuJoCo (``mjcf``), the generated laws in a closed
loop around MuJoCo's free-floating multibody dynamics, and MuJoCo's equations against ours.

MuJoCo (PyPI ``mujoco``) is an optional dependency, imported only where it is used
(``engine.require_mujoco``): ``pip install 'sc-teleop[mujoco]'``."""
