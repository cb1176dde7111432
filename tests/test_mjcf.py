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
from sc_teleop.harness.dynamics import backend
from sc_teleop.harness.dynamics.mjcf import ACTUATORS, BASE_BODY, BASE_JOINT, EE_SITE, KV_DEFAULT, body_name, joint_name, mjcf
from sc_teleop.harness.paths import PACKAGE
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.errors import UsageError
from sc_teleop.symbolic.model import Model
from sc_teleop.symbolic.rotations import rpy, snap
from sc_teleop.symbolic.urdf import import_urdf, to_toml

MODELS = PACKAGE / "models"
SHIPPED = ("rrc7", "rrc7_reading_b", "panda", "ur5")
IMPORTED = "ur5_small_base"
#: MuJoCo diagonalizes ``fullinertia`` (principal moments + iquat): the tensor back, relative to its norm
INERTIA_TOL = 1e-12
#: a rotation MuJoCo stores as a quaternion, back as a matrix (entries)
FRAME_TOL = 1e-15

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
def test_frames_are_spacedyn_link_frames(loaded):
    """Symbolic/MATH.md section 1: the base frame at the base centroid (not turned onto the
    principal axes of a full I0), link i at p_i turned by Rx Ry Rz(Qi), its centroid at
    -cc(:,i,i), the next joint at cc(:,i,i+1) - cc(:,i,i), the end effector at ce - cc(:,n,n)."""
    model, m = loaded
    mo = backend.mujoco()
    base, links, _ = _ids(model, m)
    assert m.body_pos[base].tolist() == [0.0, 0.0, 0.0] and m.body_quat[base].tolist() == [1.0, 0.0, 0.0, 0.0]
    assert m.body_ipos[base].tolist() == [0.0, 0.0, 0.0]
    pos = model.c0
    for i, (b, lk) in enumerate(zip(links, model.links, strict=True)):
        assert m.body_parentid[b] == (base if i == 0 else links[i - 1])
        np.testing.assert_array_equal(m.body_pos[b], pos)
        np.testing.assert_allclose(_quat_to_R(m.body_quat[b]), snap(rpy(lk.Qi)), rtol=0, atol=FRAME_TOL)
        np.testing.assert_array_equal(m.body_ipos[b], -lk.cc_own)
        pos = (lk.cc_next if lk.cc_next is not None else model.ce) - lk.cc_own
    site = mo.mj_name2id(m, mo.mjtObj.mjOBJ_SITE, EE_SITE)
    assert m.site_bodyid[site] == links[-1]
    np.testing.assert_array_equal(m.site_pos[site], model.ce - model.links[-1].cc_own)
    np.testing.assert_allclose(_quat_to_R(m.site_quat[site]), snap(rpy(model.Qe)), rtol=0, atol=FRAME_TOL)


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
