"""The MJCF export (harness/dynamics/mjcf.py, ``sc-teleop mjcf``) and MuJoCo as an optional
dependency (harness/dynamics/backend.py): every shipped model and an imported URDF arm load
in MuJoCo with our masses (exactly) and inertia tensors (to 1e-12), the frames of
symbolic/MATH.md section 1, hinges about z, a free-floater's options, the joint ranges and
the rate and effort limits as actuator ranges; the text is deterministic; the command's
errors are one line and exit 2; without MuJoCo, or with MJCF that MuJoCo rejects, the
error is one line naming the install command or MuJoCo's message."""

from __future__ import annotations

import importlib
import math
from pathlib import Path

import numpy as np
import pytest

from sc_teleop.harness.cli import main
from sc_teleop.harness.configs import random_phi, random_quat
from sc_teleop.harness.dynamics import backend
from sc_teleop.harness.dynamics.mjcf import ACTUATORS, BASE_BODY, BASE_JOINT, EE_SITE, KV_DEFAULT, body_name, joint_name, mjcf
from sc_teleop.harness.paths import PACKAGE
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.errors import UsageError
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.model import Model
from sc_teleop.symbolic.rotations import rpy, snap
from sc_teleop.symbolic.urdf import import_urdf, to_toml

MODELS = PACKAGE / "models"
SHIPPED = ("rrc7", "rrc7_reading_b", "panda", "ur5")
IMPORTED = "ur5_small_base"
#: MuJoCo diagonalizes ``fullinertia`` (principal moments + iquat): the tensor back, relative to its norm
INERTIA_TOL = 1e-12
#: MuJoCo's forward kinematics of the export against ours: points relative to the reach, rotations
KINEMATICS_TOL = 1e-12
#: random base poses and joint angles of the kinematics check
POSES = 12

needs_mujoco = pytest.mark.requires("mujoco")


def _model(name: str, tmp_path: Path) -> Model:
    if name != IMPORTED:
        return load_model(MODELS / f"{name}.toml")
    imp = import_urdf(MODELS / "urdf" / "ur5_robot.urdf", base_mass=300.0, base_inertia=[90.0, 60.0, 40.0],
                      tip="tool0", mount=[0.4, -0.1, -0.9], name=IMPORTED)
    path = tmp_path / f"{IMPORTED}.toml"
    path.write_text(to_toml(imp, "tests/test_mjcf.py"))
    return load_model(path)


@pytest.fixture(params=[*SHIPPED, IMPORTED])
def loaded(request, tmp_path):
    """(model, its MJCF loaded in MuJoCo with the default velocity servos)."""
    model = _model(request.param, tmp_path)
    return model, backend.load_mjcf(mjcf(model), model.name)


def _ids(mj, m) -> tuple[int, list[int], list[int]]:
    """(base body, link bodies 1..n, hinges 1..n) by name."""
    mo = backend.mujoco()
    body = lambda name: mo.mj_name2id(m, mo.mjtObj.mjOBJ_BODY, name)  # noqa: E731
    joint = lambda name: mo.mj_name2id(m, mo.mjtObj.mjOBJ_JOINT, name)  # noqa: E731
    n = mj.n
    return body(BASE_BODY), [body(body_name(i)) for i in range(1, n + 1)], [joint(joint_name(i)) for i in range(1, n + 1)]


def _quat_to_R(q: np.ndarray) -> np.ndarray:
    R = np.empty(9)
    backend.mujoco().mju_quat2Mat(R, np.asarray(q, dtype=float))
    return R.reshape(3, 3)


@needs_mujoco
@pytest.mark.parametrize("actuators", ACTUATORS)
def test_every_model_loads_with_every_actuator_kind(actuators, tmp_path):
    for name in (*SHIPPED, IMPORTED):
        model = _model(name, tmp_path)
        m = backend.load_mjcf(mjcf(model, actuators), model.name)
        assert (m.nq, m.nv, m.nu) == (7 + model.n, 6 + model.n, 0 if actuators == "none" else model.n), name


@needs_mujoco
def test_masses_exact_and_inertia_tensors_to_1e_12(loaded):
    model, m = loaded
    base, links, _ = _ids(model, m)
    ours = [(model.m0, model.I0)] + [(lk.mass, lk.inertia) for lk in model.links]
    for b, (mass, inertia) in zip([base, *links], ours, strict=True):
        assert m.body_mass[b] == mass, (model.name, b)          # exactly: geoms add no mass
        R = _quat_to_R(m.body_iquat[b])
        back = R @ np.diag(m.body_inertia[b]) @ R.T
        assert np.abs(back - inertia).max() <= INERTIA_TOL * np.linalg.norm(inertia), (model.name, b)
    assert m.body_subtreemass[base] == pytest.approx(model.total_mass, rel=1e-15)


@needs_mujoco
def test_the_tree_is_a_chain_from_the_base_at_its_centroid(loaded):
    model, m = loaded
    base, links, _ = _ids(model, m)
    assert m.body_parentid[base] == 0 and m.body_ipos[base].tolist() == [0.0, 0.0, 0.0]
    for i, b in enumerate(links):
        assert m.body_parentid[b] == (base if i == 0 else links[i - 1])
    assert m.site_bodyid[backend.mujoco().mj_name2id(m, backend.mujoco().mjtObj.mjOBJ_SITE, EE_SITE)] == links[-1]


@needs_mujoco
def test_mujocos_kinematics_of_the_export_are_ours(loaded):
    """The export against quantities it was not made from: at random base poses and joint
    angles, MuJoCo's own forward kinematics of the MJCF put the joint points, the hand (its
    point and frame) and the system centroid, relative to the base centroid, where our
    kinematics does (the CasADi functions of symbolic/MATH.md section 1: kinematics,
    joint_positions), to KINEMATICS_TOL of the arm's reach: every frame, offset, hinge axis
    and link mass of the export in one comparison (a wrong one moves a point or the hand)."""
    model, m = loaded
    mo = backend.mujoco()
    base, _, hinges = _ids(model, m)
    site = mo.mj_name2id(m, mo.mjtObj.mjOBJ_SITE, EE_SITE)
    fns = Builder(model).functions()
    # MuJoCo's compiler takes a site rotated within its own tolerance of its body as in the
    # body's frame (site_sameframe) and its kinematics then drops that rotation: UR5's hand
    # carries its URDF's rounding residue (a rotation about x of a few 1e-12 rad), which the entries may lose
    local = snap(rpy(model.Qe))
    same = int(m.site_sameframe[site]) in (int(mo.mjtSameFrame.mjSAMEFRAME_BODY), int(mo.mjtSameFrame.mjSAMEFRAME_BODYROT))
    rot_tol = KINEMATICS_TOL + (3.0 * float(np.abs(local - np.eye(3)).max()) if same else 0.0)
    d = mo.MjData(m)
    rng = np.random.default_rng(8)
    reach = 0.0
    for quat, phi in zip(random_quat(rng, POSES), random_phi(rng, POSES, model.n), strict=True):
        d.qpos[:3], d.qpos[3:7], d.qpos[7:] = rng.normal(0.0, 2.0, 3), quat, phi
        mo.mj_kinematics(m, d)
        mo.mj_comPos(m, d)
        r0 = d.xpos[base].copy()
        p_e, R_e, r_0g = (np.array(v) for v in fns["kinematics"](quat, phi))
        p_j = np.array(fns["joint_positions"](quat, phi))
        reach = max(reach, float(np.abs(p_e).max()), float(np.abs(p_j).max()))
        tol = KINEMATICS_TOL * max(reach, 1.0)
        assert np.abs(d.site_xpos[site] - r0 - p_e.ravel()).max() <= tol
        assert np.abs(d.site_xmat[site].reshape(3, 3) - R_e).max() <= rot_tol
        assert np.abs(d.xanchor[hinges] - r0 - p_j.T).max() <= tol
        assert np.abs(d.subtree_com[base] - r0 - r_0g.ravel()).max() <= tol


@needs_mujoco
def test_hinges_about_z_and_a_free_base(loaded):
    model, m = loaded
    mo = backend.mujoco()
    _, links, hinges = _ids(model, m)
    free = mo.mj_name2id(m, mo.mjtObj.mjOBJ_JOINT, BASE_JOINT)
    assert m.jnt_type[free] == mo.mjtJoint.mjJNT_FREE and m.jnt_qposadr[free] == 0
    for i, (j, b) in enumerate(zip(hinges, links, strict=True)):
        assert m.jnt_type[j] == mo.mjtJoint.mjJNT_HINGE and m.jnt_bodyid[j] == b
        assert m.jnt_axis[j].tolist() == [0.0, 0.0, 1.0] and m.jnt_pos[j].tolist() == [0.0, 0.0, 0.0]
        assert m.jnt_qposadr[j] == 7 + i and m.jnt_dofadr[j] == 6 + i      # qpos = [r_0, quat, phi]


@needs_mujoco
def test_free_floating_no_gravity_contacts_armature_damping_or_friction(loaded):
    model, m = loaded
    mo = backend.mujoco()
    assert m.opt.gravity.tolist() == [0.0, 0.0, 0.0]
    assert m.opt.disableflags & mo.mjtDisableBit.mjDSBL_CONTACT
    for arr in (m.dof_armature, m.dof_damping, m.dof_frictionloss, m.jnt_stiffness):
        assert not np.any(arr)
    assert not np.any(m.geom_contype) and not np.any(m.geom_conaffinity)


@needs_mujoco
def test_joint_ranges_and_actuator_limits_are_the_models(loaded):
    """Ranges as the model's angle_range; velocity servos: gain kv, control range the rate
    limit, force range the effort limit; a limit the model does not give is none."""
    model, m = loaded
    _, _, hinges = _ids(model, m)
    for i, (j, lk) in enumerate(zip(hinges, model.links, strict=True)):
        assert bool(m.jnt_limited[j]) == math.isfinite(lk.phi_min)
        if math.isfinite(lk.phi_min):
            assert m.jnt_range[j].tolist() == [lk.phi_min, lk.phi_max]
        assert m.actuator_trnid[i][0] == j
        assert m.actuator_gainprm[i][0] == KV_DEFAULT and m.actuator_biasprm[i][2] == -KV_DEFAULT
        for limited, rng, limit in ((m.actuator_ctrllimited, m.actuator_ctrlrange, lk.phidot_max),
                                    (m.actuator_forcelimited, m.actuator_forcerange, lk.effort_limit)):
            assert bool(limited[i]) == math.isfinite(limit), (model.name, i)
            if math.isfinite(limit):
                assert rng[i].tolist() == [-limit, limit]


@needs_mujoco
def test_torque_motors_take_the_effort_limits(tmp_path):
    for name, limited in (("panda", True), ("rrc7", False)):      # rrc7 gives no effort limits
        model = _model(name, tmp_path)
        m = backend.load_mjcf(mjcf(model, "torque"), model.name)
        assert m.actuator_ctrllimited.tolist() == [limited] * model.n
        if limited:
            assert m.actuator_ctrlrange.tolist() == [[-e, e] for e in model.effort_max]
        assert m.actuator_gainprm[:, 0].tolist() == [1.0] * model.n and not np.any(m.actuator_biasprm)


@needs_mujoco
def test_a_model_without_ranges_has_unlimited_joints(tmp_path):
    text = (MODELS / "rrc7.toml").read_text()
    p = tmp_path / "free.toml"
    p.write_text("".join(ln for ln in text.splitlines(keepends=True)
                         if not ln.startswith(("angle_range =", "rate_limit =", "start =", "assumed ="))))
    model = load_model(p)
    m = backend.load_mjcf(mjcf(model), model.name)
    assert not np.any(m.jnt_limited) and not np.any(m.actuator_ctrllimited) and not np.any(m.actuator_forcelimited)


@needs_mujoco
def test_names_and_descriptions_are_escaped(tmp_path):
    text = (MODELS / "rrc7.toml").read_text()
    text = text.replace('name = "rrc7"', 'name = "arm \\"A\\" & <B>"', 1)
    text = text.replace("description = ", 'description = "a -- b -"\n_old_description = ', 1)
    p = tmp_path / "odd.toml"
    p.write_text("".join(ln for ln in text.splitlines(keepends=True) if not ln.startswith("_old_description")))
    model = load_model(p)
    assert model.name == 'arm "A" & <B>' and model.description == "a -- b -"
    m = backend.load_mjcf(mjcf(model), model.name)
    assert m.nbody == 2 + model.n


def test_text_is_deterministic_and_the_cli_writes_it(tmp_path, capsys):
    for name in SHIPPED:
        model = _model(name, tmp_path)
        assert mjcf(model) == mjcf(model)
        out = tmp_path / f"{name}.xml"
        assert main(["mjcf", "--model", str(MODELS / f"{name}.toml"), "--out", str(out), "--actuators", "torque",
                     "--kv", "500"]) == 0
        assert out.read_text() == mjcf(model, "torque", 500.0)
    assert main(["mjcf", "--model", str(MODELS / "ur5.toml")]) == 0
    assert capsys.readouterr().out.endswith(mjcf(_model("ur5", tmp_path)))


@pytest.mark.parametrize("argv, words", [
    (["mjcf", "--kv", "0"], "--kv must be a positive number"),
    (["mjcf", "--kv", "nan"], "--kv must be a positive number"),
    (["mjcf", "--kv", "-3"], "--kv must be a positive number"),
    (["mjcf", "--out", "/dev/null/m.xml"], "cannot"),
    (["mjcf", "--out", "/proc/m.xml"], "cannot"),
])
def test_cli_errors_are_one_line_exit_2(argv, words, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("sc-teleop: error: ") and words in err[0], err


def test_bad_step_or_integrator_is_a_usage_error():
    model = load_model()
    with pytest.raises(UsageError, match="physics step"):
        mjcf(model, timestep=0.0)
    with pytest.raises(UsageError, match="integrator must be one of"):
        mjcf(model, integrator="leapfrog")
    with pytest.raises(UsageError, match="--actuators must be one of"):
        mjcf(model, actuators="hydraulic")


def test_without_mujoco_the_error_names_the_install_command(monkeypatch):
    real = importlib.import_module

    def no_mujoco(name, *args, **kwargs):
        if name == "mujoco" or name.startswith("mujoco."):
            raise ImportError("No module named 'mujoco'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(importlib, "import_module", no_mujoco)
    with pytest.raises(backend.MujocoMissing) as e:
        backend.mujoco()
    assert isinstance(e.value, UsageError)
    assert str(e.value) == f"MuJoCo is not installed: {backend.MUJOCO_INSTALL}"
    assert "pip install 'sc-teleop[mujoco]'" in str(e.value)


@needs_mujoco
def test_mjcf_that_mujoco_rejects_is_the_models_error_with_mujocos_message():
    text = mjcf(load_model())
    corrupt = text.replace("<freejoint", "<freejoint bogus=\"1\"", 1)
    with pytest.raises(backend.MujocoRejects) as e:
        backend.load_mjcf(corrupt, "rrc7")
    msg = str(e.value)
    assert msg.startswith("model 'rrc7': MuJoCo rejects its MJCF: ") and "bogus" in msg and "\n" not in msg
    with pytest.raises(backend.MujocoRejects, match="model 'rrc7': MuJoCo rejects its MJCF: .+"):
        backend.load_mjcf(text[: len(text) // 2], "rrc7")
