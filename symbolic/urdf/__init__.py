"""URDF import: a serial arm in URDF -> our model (SpaceDyn notation) on a user-supplied
free-flying base (``sc-teleop import-urdf``, and ``[urdf]`` sections of model files).

Parsed with ``xml.etree.ElementTree`` only (no meshes, no ROS). Conventions:

* **URDF frames.** A joint's child link frame is ``T_parent_link * T_origin * Rot(axis, q)``
  with ``T_origin`` from ``<origin xyz rpy>``, URDF rpy being ``R = Rz(yaw) Ry(pitch)
  Rx(roll)``; ``<axis>`` (default ``1 0 0``, normalized here) is in the joint (= child link)
  frame.
* **Bodies.** Fixed joints, and movable joints named with ``freeze`` (held at position 0),
  fold their child link into the parent: masses add, the centroid is mass-weighted, the
  inertia tensors (full 3x3, ``<inertial><origin rpy>`` applied) add with the
  parallel-axis theorem. Each remaining (revolute or continuous) joint starts a body whose
  *primary* link is the joint's child.
* **Our link frame** is the primary link's URDF frame turned by the constant rotation
  ``A`` that maps z onto the joint axis (``A = E`` for axis z; the smallest rotation for
  ``z . axis >= 0``, composed with ``Rx(pi)`` otherwise): ``Rot(axis, q) = A Rz(q) A^T``, so
  our joint i is about the link z axis as symbolic/kinematics.py requires. The body's
  centroid, inertia and child offsets are expressed in that frame.
* ``joint_rpy`` Qi is the exact SpaceDyn decomposition ``Rx(Q1) Ry(Q2) Rz(Q3)`` of the
  rotation of frame i in frame i-1; angles within 1e-12 of a multiple of pi/2 are snapped
  to it (written as "pi/2" etc.), all other numbers are kept to full precision.
* **Base.** The URDF root link (with everything fixed to it) is rigidly attached to the
  satellite: its frame origin at ``mount`` (base frame, relative to the satellite's
  centroid; default: the default model's c0), its axes the base axes. Its mass is folded
  into the base, which moves the base centroid: m0, I0 (then possibly a full 3x3) and c0
  describe the satellite plus root link, c0 measured from the new centroid.
* **End effector**: the origin and axes of the ``tip`` link's frame (default: the leaf of
  the movable tree); ce and Qe relative to the last moving body's centroid and frame.
* **Limits.** Our joint angle is the URDF joint position (``Rot(axis, q) = A Rz(q) A^T``),
  so ``<limit>`` carries over unchanged: a revolute joint's ``velocity`` (if > 0) becomes
  ``rate_limit``, its ``effort`` (if > 0) ``effort_limit`` and ``lower``, ``upper`` (if
  lower < upper) ``angle_range``; a continuous joint has no range, only ``rate_limit`` and
  ``effort_limit``; frozen and fixed joints contribute nothing.

Every error is a :class:`symbolic.model.ModelError`, one line naming the file and the
URDF element (``joint[NAME]``, ``link[NAME]``) or the option.

The package: ``reader`` (the URDF XML as links and joints), ``importer`` (the arm as
bodies, the chain, mass properties, our frames: ``import_urdf``), ``writer`` (the
imported arm as model-file text: ``to_toml``).
"""

from .importer import CLI_FIELDS, Imported, import_urdf, joint_limits
from .writer import to_toml

__all__ = ["CLI_FIELDS", "Imported", "import_urdf", "joint_limits", "to_toml"]
