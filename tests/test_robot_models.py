"""Checks mjx_harvest's own FR3 and Gen3 models against the official kinematic skeletons.

The reference skeletons (Menagerie models with the meshes stripped) live outside the repository,
in ``shared/reference_models/menagerie`` beside it. Both models are loaded with C MuJoCo
(float64) and compared at random joint configurations: body and site poses (m), the joint-space
mass matrix (kg m^2, armature zeroed in both) and the gravity torques (N m). The joint names,
ranges (rad) and actuator limits (N m) are checked against numbers written here with their
source.
"""

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mujoco import mjx

from mjx_harvest.assets import asset_path

REFERENCE_DIR = Path(__file__).resolve().parents[1].parent / "shared" / "reference_models" / "menagerie"

N_CONFIGS = 20
POS_TOL = 1e-4  # m: body and site positions
ROT_TOL = 1e-6  # rotation-matrix entries (dimensionless)
REL_TOL = 1e-3  # relative Frobenius error of the mass matrix, relative error of gravity torques


@dataclass(frozen=True)
class Robot:
    name: str
    ours: tuple[str, str]  # asset_path parts
    reference: str  # path under REFERENCE_DIR
    bodies: tuple[str, ...]
    joints: tuple[str, ...]
    site: str
    # Joint ranges [rad]; None = continuous joint (no limit).
    ranges: tuple[tuple[float, float] | None, ...]
    torque_limits: tuple[float, ...]  # N m, symmetric ctrlrange and forcerange of each motor
    damping: tuple[float, ...]  # N m s/rad
    armature: tuple[float, ...]  # kg m^2
    frictionloss: tuple[float, ...]  # N m


ROBOTS = [
    Robot(
        name="fr3",
        ours=("fr3", "fr3.xml"),
        reference="franka_fr3/fr3_kinematic.xml",
        bodies=("base",) + tuple(f"fr3_link{i}" for i in range(8)),
        joints=tuple(f"fr3_joint{i}" for i in range(1, 8)),
        site="attachment_site",
        # Franka FR3 datasheet joint limits (as in the Menagerie FR3).
        ranges=(
            (-2.7437, 2.7437),
            (-1.7837, 1.7837),
            (-2.9007, 2.9007),
            (-3.0421, -0.1518),
            (-2.8065, 2.8065),
            (0.5445, 4.5169),
            (-3.0159, 3.0159),
        ),
        # Franka FR3 datasheet: maximum joint torques.
        torque_limits=(87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0),
        # Menagerie FR3 joint parameters.
        damping=(0.21,) * 7,
        armature=(0.195,) * 4 + (0.074,) * 3,
        frictionloss=(1.137, 1.137, 1.137, 1.137, 0.763, 0.44, 0.248),
    ),
    Robot(
        name="gen3",
        ours=("gen3", "gen3.xml"),
        reference="kinova_gen3/gen3_kinematic.xml",
        bodies=(
            "base_link",
            "shoulder_link",
            "half_arm_1_link",
            "half_arm_2_link",
            "forearm_link",
            "spherical_wrist_1_link",
            "spherical_wrist_2_link",
            "bracelet_link",
        ),
        joints=tuple(f"joint_{i}" for i in range(1, 8)),
        site="pinch_site",
        # Menagerie Gen3 (from Kinova's kortex_description): joints 1, 3, 5, 7 are continuous.
        ranges=(None, (-2.24, 2.24), None, (-2.57, 2.57), None, (-2.09, 2.09), None),
        # Effort limits of kortex_description's Gen3 URDF.
        torque_limits=(39.0, 39.0, 39.0, 39.0, 9.0, 9.0, 9.0),
        # The reference gives no joint damping, armature or friction.
        damping=(0.0,) * 7,
        armature=(0.0,) * 7,
        frictionloss=(0.0,) * 7,
    ),
]


def _ids(robot: Robot) -> str:
    return robot.name


@pytest.fixture(params=ROBOTS, ids=_ids)
def robot(request) -> Robot:
    return request.param


def _load_ours(robot: Robot) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(asset_path(*robot.ours)))


def _load_reference(robot: Robot) -> mujoco.MjModel:
    path = REFERENCE_DIR / robot.reference
    if not path.exists():
        pytest.fail(f"reference model missing: {path}")
    return mujoco.MjModel.from_xml_path(str(path))


def _qpos_order(model: mujoco.MjModel, joints: tuple[str, ...]) -> np.ndarray:
    """qpos addresses of the named hinge joints, in the given order."""
    return np.array([model.jnt_qposadr[model.joint(name).id] for name in joints])


def _sample_configs(robot: Robot, n: int, seed: int = 0) -> np.ndarray:
    """n joint configurations [rad], uniform within the expected ranges ([-pi, pi] if continuous)."""
    lo = np.array([r[0] if r is not None else -np.pi for r in robot.ranges])
    hi = np.array([r[1] if r is not None else np.pi for r in robot.ranges])
    return np.random.default_rng(seed).uniform(lo, hi, size=(n, len(robot.joints)))


def _quat_dist(q1: np.ndarray, q2: np.ndarray) -> float:
    """1 - |<q1, q2>| for unit quaternions (0 when they give the same rotation)."""
    return float(1.0 - abs(np.dot(q1, q2)))


def test_kinematics_and_dynamics_match_reference(robot: Robot):
    """Body/site poses (m), mass matrix (kg m^2) and gravity torques (N m) equal the reference's."""
    ours, ref = _load_ours(robot), _load_reference(robot)
    for m in (ours, ref):
        m.dof_armature[:] = 0.0  # the mass matrix is compared without rotor inertia
    assert ours.nv == ref.nv == len(robot.joints)
    d_ours, d_ref = mujoco.MjData(ours), mujoco.MjData(ref)
    adr_ours, adr_ref = _qpos_order(ours, robot.joints), _qpos_order(ref, robot.joints)
    # Dofs of hinge joints: same order as qpos here; mapped explicitly all the same.
    dof_ours = np.array([ours.jnt_dofadr[ours.joint(j).id] for j in robot.joints])
    dof_ref = np.array([ref.jnt_dofadr[ref.joint(j).id] for j in robot.joints])

    errs = {"pos": 0.0, "rot": 0.0, "quat": 0.0, "site_pos": 0.0, "site_rot": 0.0, "M": 0.0, "g": 0.0}
    M_ours = np.zeros((ours.nv, ours.nv))
    M_ref = np.zeros((ref.nv, ref.nv))
    for q in _sample_configs(robot, N_CONFIGS):
        d_ours.qpos[adr_ours] = q
        d_ref.qpos[adr_ref] = q
        d_ours.qvel[:] = 0.0
        d_ref.qvel[:] = 0.0
        mujoco.mj_forward(ours, d_ours)
        mujoco.mj_forward(ref, d_ref)

        for body in robot.bodies:
            bo, br = d_ours.body(body), d_ref.body(body)
            errs["pos"] = max(errs["pos"], float(np.max(np.abs(bo.xpos - br.xpos))))
            errs["rot"] = max(errs["rot"], float(np.max(np.abs(bo.xmat - br.xmat))))
            errs["quat"] = max(errs["quat"], _quat_dist(bo.xquat, br.xquat))

        so, sr = d_ours.site(robot.site), d_ref.site(robot.site)
        errs["site_pos"] = max(errs["site_pos"], float(np.max(np.abs(so.xpos - sr.xpos))))
        errs["site_rot"] = max(errs["site_rot"], float(np.max(np.abs(so.xmat - sr.xmat))))

        # mujoco 3.17: mj_fullM(m, d, dst) reads the sparse inertia from d.
        mujoco.mj_fullM(ours, d_ours, M_ours)
        mujoco.mj_fullM(ref, d_ref, M_ref)
        Mo = M_ours[np.ix_(dof_ours, dof_ours)]
        Mr = M_ref[np.ix_(dof_ref, dof_ref)]
        errs["M"] = max(errs["M"], float(np.linalg.norm(Mo - Mr) / np.linalg.norm(Mr)))

        # With qvel = 0, qfrc_bias is the gravity torque vector [N m].
        go, gr = d_ours.qfrc_bias[dof_ours], d_ref.qfrc_bias[dof_ref]
        errs["g"] = max(errs["g"], float(np.linalg.norm(go - gr) / np.linalg.norm(gr)))

    print(f"{robot.name} max errors: " + ", ".join(f"{k}={v:.3g}" for k, v in errs.items()))
    assert errs["pos"] < POS_TOL, errs
    assert errs["rot"] < ROT_TOL, errs
    assert errs["quat"] < ROT_TOL, errs
    assert errs["site_pos"] < POS_TOL, errs
    assert errs["site_rot"] < ROT_TOL, errs
    assert errs["M"] < REL_TOL, errs
    assert errs["g"] < REL_TOL, errs


def test_inertials_match_reference(robot: Robot):
    """Every named body has the reference's mass (kg), inertia (kg m^2) and inertial frame."""
    ours, ref = _load_ours(robot), _load_reference(robot)
    for body in robot.bodies:
        bo, br = ours.body(body), ref.body(body)
        np.testing.assert_allclose(bo.mass, br.mass, rtol=1e-6, atol=1e-9, err_msg=body)
        np.testing.assert_allclose(bo.inertia, br.inertia, rtol=1e-6, atol=1e-12, err_msg=body)
        np.testing.assert_allclose(bo.ipos, br.ipos, atol=1e-9, err_msg=body)
        assert _quat_dist(bo.iquat, br.iquat) < 1e-9 or br.mass[0] == 0.0, body


def test_joints_and_actuators(robot: Robot):
    """Joint names, ranges [rad] and parameters; one torque motor per joint with the real limits [N m]."""
    m = _load_ours(robot)
    names = tuple(m.joint(i).name for i in range(m.njnt))
    assert names == robot.joints
    assert np.all(m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
    for i, expected in enumerate(robot.ranges):
        if expected is None:
            assert not m.jnt_limited[i], names[i]
        else:
            assert m.jnt_limited[i], names[i]
            np.testing.assert_allclose(m.jnt_range[i], expected, atol=1e-12, err_msg=names[i])
    np.testing.assert_allclose(m.dof_damping, robot.damping, atol=1e-12)
    np.testing.assert_allclose(m.dof_armature, robot.armature, atol=1e-12)
    np.testing.assert_allclose(m.dof_frictionloss, robot.frictionloss, atol=1e-12)

    assert m.nu == len(robot.joints)
    for i, (joint, limit) in enumerate(zip(robot.joints, robot.torque_limits)):
        act = m.actuator(i)
        assert act.name == joint
        assert m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
        assert act.trnid[0] == m.joint(joint).id
        assert act.gear[0] == 1.0
        # Motor: force = gain * ctrl, gain 1, no bias (biastype none), no activation dynamics.
        assert m.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_NONE
        assert m.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_FIXED
        assert m.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_NONE
        assert act.gainprm[0] == 1.0
        assert m.actuator_ctrllimited[i] and m.actuator_forcelimited[i]
        np.testing.assert_allclose(act.ctrlrange, (-limit, limit), err_msg=joint)
        np.testing.assert_allclose(act.forcerange, (-limit, limit), err_msg=joint)


def test_options_and_collision_geometry(robot: Robot):
    """1 kHz implicitfast; primitive collision geoms only (no mesh/cylinder) in the contact scheme."""
    m = _load_ours(robot)
    assert m.opt.timestep == pytest.approx(0.001)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.nmesh == 0
    assert m.ngeom > 0
    allowed = {mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_BOX}
    moving = set()
    for g in range(m.ngeom):
        gtype = mujoco.mjtGeom(m.geom_type[g])
        assert gtype not in (mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_CYLINDER)
        if m.geom_contype[g] or m.geom_conaffinity[g]:
            assert gtype in allowed, gtype
            assert (m.geom_contype[g], m.geom_conaffinity[g], m.geom_group[g]) == (1, 2, 3)
            assert m.geom_condim[g] == 3 and m.geom_margin[g] == 0.0
            moving.add(m.geom_bodyid[g])
        else:
            assert m.geom_group[g] == 2  # visual geom
    # Every moving link has collision geometry; nothing is attached to the world body itself.
    assert 0 not in m.geom_bodyid
    for name in robot.bodies:
        body = m.body(name)
        if m.body_jntnum[body.id] > 0:
            assert body.id in moving, name
    # The robot is the only thing under worldbody: one subtree rooted at the first body.
    assert m.nbody == len(robot.bodies) + 1


def test_compiles_in_mjx(robot: Robot):
    """The model converts to an MJX model (no unsupported geom pairs or options)."""
    m = _load_ours(robot)
    mx = mjx.put_model(m)
    assert mx.nq == m.nq == len(robot.joints)
