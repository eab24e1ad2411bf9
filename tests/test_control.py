"""Checks mjx_harvest.control (OSC on MJX) against an independent numpy + C MuJoCo reference.

The reference (``_reference_osc``) is written here in plain numpy from C MuJoCo's float64
quantities: J from ``mj_jacSite``, M from ``mj_fullM``, g(q) = ``qfrc_bias`` at qvel = 0 and the
Coriolis-inclusive bias = ``qfrc_bias`` at the actual qvel. It forms the law literally as
``tau = M Jbar xdd_ref + g + (I - J^T Jbar^T) tau_null`` with an explicit M^-1, Jbar and Lambda,
not the ``J^T Lambda`` shortcut that control.py uses.

Each (model, precision) pair compiles ONE jitted, vmapped function (``_make_eval``) that runs
``mjx.forward`` and every control.py call the tests need; module-scoped fixtures evaluate it
once on a batch of states and hand numpy arrays to the tests. float64 runs inside
``jax.enable_x64(True)`` (model ``put_model``ed, data made, traced and run inside it); float32
runs inside ``jax.enable_x64(False)``.

Units: q [rad], qdot [rad/s], x [m], torques [N m], kp [1/s^2], kd [1/s], J [m/rad],
M [kg m^2]. Relative errors are ratios of Euclidean norms (dimensionless).
"""

import os

os.environ.setdefault("MUJOCO_GL", "disable")  # before mujoco: no GLFW probe subprocesses

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import mjx_harvest  # noqa: E402,F401  (sets XLA flags and MUJOCO_GL before jax computes)
from mjx_harvest import control  # noqa: E402
from mjx_harvest.assets import asset_path  # noqa: E402
from mjx_harvest.envs.harvest_scene import TCP_SITE, build_model  # noqa: E402
from mujoco import mjx  # noqa: E402

N_REF = 32  # random states compared with the reference per (model, precision), >= 16
N_BATCH_F32_FR3 = 4096  # float32 FR3 batch: N_REF reference rows + singular and random rows
DAMPING = control.DEFAULT_SINGULAR_DAMPING  # [m^2 / (kg m^2)], used by the reference too
X_DES_STD = 0.05  # m: x_des = x(q) + N(0, X_DES_STD^2) per axis
TAU_NULL_STD = 5.0  # N m
KP_RANGE = (10.0, 200.0)  # 1/s^2

REL_TOL_F32 = 1e-3  # ||tau - ref|| / ||ref|| in float32
REL_TOL_F64 = 1e-6  # ||tau - ref|| / ||ref|| in float64
JAC_ABS_TOL = 1e-9  # m/rad, max |J - J_ref| in float64
GRAV_ABS_TOL = 1e-9  # N m, max |g - g_ref| in float64
NULL_REL_TOL = 1e-9  # ||J M^-1 n|| / ||J M^-1 tau_null||, float64, damping 0
SINGULAR_REL_SIGMA = 1e-6  # sigma_min(J) / sigma_max(J) below which J counts as rank deficient
VMAP_REL_TOL = 1e-5  # ||vmapped - per-state|| / ||per-state||, float32, regular states
# float32 near the singularity, where rounding in Lambda is amplified by
# cond = cond(J M^-1 J^T + damping I) (up to ~3.6e5 for the FR3 with the default damping):
# rel err vs the float64 reference < SINGULAR_EPS_FACTOR * eps32 * cond (at most ~0.43),
# vmapped vs per-state rel difference < VMAP_SINGULAR_EPS_FACTOR * eps32 * cond (at most ~0.04).
SINGULAR_EPS_FACTOR = 10.0
VMAP_SINGULAR_EPS_FACTOR = 1.0

OSC_KEYS = ("tau", "tau_cor")  # outputs with the default (non-zero) damping


# ----------------------------------------------------------------------------- models, states


def _fr3_model() -> tuple[mujoco.MjModel, int]:
    mm = mujoco.MjModel.from_xml_path(str(asset_path("fr3", "fr3.xml")))
    return mm, mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, "attachment_site")


def _harvest_model() -> tuple[mujoco.MjModel, int]:
    mm = build_model(3, 4)
    return mm, mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE)


def _site_pos(mm: mujoco.MjModel, site_id: int, q: np.ndarray) -> np.ndarray:
    d = mujoco.MjData(mm)
    d.qpos[:] = q
    mujoco.mj_kinematics(mm, d)
    return d.site_xpos[site_id].copy()


def _c_jacobian(mm: mujoco.MjModel, site_id: int, q: np.ndarray) -> np.ndarray:
    d = mujoco.MjData(mm)
    d.qpos[:] = q
    mujoco.mj_forward(mm, d)
    jac = np.zeros((3, mm.nv))
    mujoco.mj_jacSite(mm, d, jac, None, site_id)
    return jac


def _random_states(mm: mujoco.MjModel, site_id: int, n: int, seed: int) -> dict:
    """n states: q uniform in the joint ranges, qdot ~ N(0, 1), x_des near the site, etc."""
    # The arms here have hinge joints only, all limited, one qpos and one dof each.
    assert mm.nq == mm.nv == mm.njnt
    assert np.all(mm.jnt_type == mujoco.mjtJoint.mjJNT_HINGE) and np.all(mm.jnt_limited)
    rng = np.random.default_rng(seed)
    lo, hi = mm.jnt_range[:, 0], mm.jnt_range[:, 1]
    return _states_at(mm, site_id, rng.uniform(lo, hi, size=(n, mm.nq)), rng)


def _states_at(mm: mujoco.MjModel, site_id: int, q: np.ndarray, rng: np.random.Generator) -> dict:
    """States at configurations q [n, nq] with random velocities, targets, null torques, gains."""
    n = q.shape[0]
    x = np.stack([_site_pos(mm, site_id, qi) for qi in q])
    return dict(
        q=q,
        qvel=rng.normal(0.0, 1.0, size=(n, mm.nv)),
        x_des=x + rng.normal(0.0, X_DES_STD, size=(n, 3)),
        tau_null=rng.normal(0.0, TAU_NULL_STD, size=(n, mm.nv)),
        kp=rng.uniform(*KP_RANGE, size=n),
    )


def _concat(*states: dict) -> dict:
    return {k: np.concatenate([s[k] for s in states]) for k in states[0]}


def _singular_fr3_q(mm: mujoco.MjModel, site_id: int) -> np.ndarray:
    """An FR3 configuration where the translational Jacobian loses rank.

    The arm is stretched to its maximal reach from the shoulder (joint 2's anchor) by
    gradient ascent on the distance, starting from q = 0 with joint 4 at its upper limit. At
    the maximum the radial direction u satisfies u^T J = 0 (no joint moves the site radially),
    so J has rank 2. Note that q = 0 with q4 = -0.1518 itself is not singular for the FR3
    (sigma_min(J) ~ 0.09 m/rad), because of the 0.0825 m elbow and 0.088 m wrist offsets.
    """
    shoulder_jnt = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, "fr3_joint2")
    d = mujoco.MjData(mm)
    jac = np.zeros((3, mm.nv))
    q = np.zeros(mm.nq)
    q[3] = mm.jnt_range[3, 1]
    for _ in range(2000):
        d.qpos[:] = q
        mujoco.mj_forward(mm, d)
        mujoco.mj_jacSite(mm, d, jac, None, site_id)
        u = d.site_xpos[site_id] - d.xanchor[shoulder_jnt]
        grad = jac.T @ (u / np.linalg.norm(u))  # d ||site - shoulder|| / dq
        if np.linalg.norm(grad) < 1e-12:
            break
        q = q + 0.5 * grad
    return q


def _singular_states(mm: mujoco.MjModel, site_id: int, n: int, seed: int) -> dict:
    """Row 0: exactly singular; row 1: q = 0 with q4 at its limit; rest: singular + tiny dq."""
    rng = np.random.default_rng(seed)
    q_sing = _singular_fr3_q(mm, site_id)
    q_up = np.zeros(mm.nq)
    q_up[3] = mm.jnt_range[3, 1]  # fr3_joint4's limit closest to 0 (-0.1518 rad)
    # Perturbations of 1e-8 to 1e-1 rad in random directions.
    dirs = rng.normal(size=(n - 2, mm.nq))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    dq = dirs * 10.0 ** rng.uniform(-8.0, -1.0, size=(n - 2, 1))
    return _states_at(mm, site_id, np.concatenate([q_sing[None], q_up[None], q_sing + dq]), rng)


# ----------------------------------------------------------------------------- numpy reference


def _reference(mm: mujoco.MjModel, site_id: int, state: dict, i: int, damping=DAMPING) -> dict:
    """Plain numpy / C MuJoCo (float64) OSC of state row i, with and without Coriolis."""
    q, qvel = state["q"][i], state["qvel"][i]
    x_des, tau_null = state["x_des"][i], state["tau_null"][i]
    kp = state["kp"][i]
    kd = 2.0 * np.sqrt(kp)
    nv = mm.nv
    d = mujoco.MjData(mm)
    d.qpos[:] = q
    d.qvel[:] = qvel
    mujoco.mj_forward(mm, d)
    jac = np.zeros((3, nv))
    mujoco.mj_jacSite(mm, d, jac, None, site_id)
    mass = np.zeros((nv, nv))
    mujoco.mj_fullM(mm, d, mass)  # mujoco 3.17 signature: mj_fullM(m, d, dst)
    bias = d.qfrc_bias.copy()  # Coriolis + centrifugal + gravity at the actual qvel [N m]
    x = d.site_xpos[site_id].copy()
    d.qvel[:] = 0.0
    mujoco.mj_forward(mm, d)
    grav = d.qfrc_bias.copy()  # g(q) [N m]

    minv = np.linalg.inv(mass)
    lam = np.linalg.inv(jac @ minv @ jac.T + damping * np.eye(3))
    jbar = minv @ jac.T @ lam  # [nv, 3] dynamically consistent generalized inverse
    xdd_ref = kp * (x_des - x) - kd * (jac @ qvel)
    null_proj = (np.eye(nv) - jac.T @ jbar.T) @ tau_null
    task = mass @ jbar @ xdd_ref
    return dict(tau=task + grav + null_proj, tau_cor=task + bias + null_proj,
                jac=jac, mass=mass, grav=grav, bias=bias)


def _rel_err(got: np.ndarray, ref: np.ndarray) -> float:
    return float(np.linalg.norm(got - ref) / np.linalg.norm(ref))


# ----------------------------------------------------------------------------- MJX evaluation


def _make_eval(m: mjx.Model, site_id: int):
    """Per-state function: mjx.forward, then every control.py output the tests look at."""
    d0 = mjx.make_data(m)
    nv = m.nv

    def evaluate(q, qvel, x_des, tau_null, kp):
        d = mjx.forward(m, d0.replace(qpos=q, qvel=qvel))
        kd = 2.0 * jnp.sqrt(kp)
        zero = jnp.zeros((), q.dtype)
        return dict(
            tau=control.osc_torque(m, d, site_id, x_des, tau_null, kp, kd),
            tau_cor=control.osc_torque(m, d, site_id, x_des, tau_null, kp, kd, coriolis=True),
            # kp = kd = 0, no damping: tau = g + (I - J^T Jbar^T) tau_null, and with tau_null = 0.
            free_null=control.osc_torque(m, d, site_id, x_des, tau_null, zero, zero, damping=0.0),
            free_zero=control.osc_torque(
                m, d, site_id, x_des, jnp.zeros(nv, q.dtype), zero, zero, damping=0.0
            ),
            jac=control.site_jacobian(m, d, site_id),
            grav=control.gravity_torque(m, d),
        )

    return evaluate


def _run(mm: mujoco.MjModel, site_id: int, state: dict, x64: bool):
    """Evaluates the states in float64 (x64) or float32; returns numpy arrays."""
    with jax.enable_x64(x64):
        m = mjx.put_model(mm)
        fn = _make_eval(m, site_id)
        args = [jnp.asarray(state[k]) for k in ("q", "qvel", "x_des", "tau_null", "kp")]
        out = jax.jit(jax.vmap(fn))(*args)
        return {k: np.asarray(v) for k, v in out.items()}


@pytest.fixture(scope="module")
def fr3():
    mm, site_id = _fr3_model()
    states = _random_states(mm, site_id, N_REF, seed=1)
    sing = _singular_states(mm, site_id, N_BATCH_F32_FR3 // 2, seed=2)
    rest = _random_states(mm, site_id, N_BATCH_F32_FR3 - N_REF - len(sing["q"]), seed=3)
    return dict(mm=mm, site_id=site_id, ref_states=states, sing_states=sing,
                batch=_concat(states, sing, rest))


@pytest.fixture(scope="module")
def harvest():
    mm, site_id = _harvest_model()
    return dict(mm=mm, site_id=site_id, ref_states=_random_states(mm, site_id, N_REF, seed=4))


@pytest.fixture(scope="module")
def fr3_f32(fr3):
    """float32 outputs over the whole 4096-state FR3 batch (rows [:N_REF] = ref_states)."""
    return _run(fr3["mm"], fr3["site_id"], fr3["batch"], x64=False)


@pytest.fixture(scope="module")
def fr3_f64(fr3):
    """float64 outputs over ref_states plus the exactly singular state (last row)."""
    sing0 = {k: v[:1] for k, v in fr3["sing_states"].items()}
    return _run(fr3["mm"], fr3["site_id"], _concat(fr3["ref_states"], sing0), x64=True)


@pytest.fixture(scope="module")
def harvest_f32(harvest):
    return _run(harvest["mm"], harvest["site_id"], harvest["ref_states"], x64=False)


@pytest.fixture(scope="module")
def harvest_f64(harvest):
    return _run(harvest["mm"], harvest["site_id"], harvest["ref_states"], x64=True)


CASES = {
    "fr3-f32": ("fr3", "fr3_f32", np.float32, REL_TOL_F32),
    "fr3-f64": ("fr3", "fr3_f64", np.float64, REL_TOL_F64),
    "harvest-f32": ("harvest", "harvest_f32", np.float32, REL_TOL_F32),
    "harvest-f64": ("harvest", "harvest_f64", np.float64, REL_TOL_F64),
}


@pytest.fixture(params=list(CASES), ids=list(CASES))
def case(request):
    model_fx, out_fx, dtype, tol = CASES[request.param]
    return dict(name=request.param, model=request.getfixturevalue(model_fx),
                out=request.getfixturevalue(out_fx), dtype=dtype, tol=tol)


# ----------------------------------------------------------------------------- tests


@pytest.mark.parametrize("key", OSC_KEYS)
def test_osc_matches_numpy_reference(case, key):
    """1 and 4: osc_torque (tau: gravity only; tau_cor: coriolis=True, full qfrc_bias at the
    actual qvel) equals the numpy reference at N_REF random states; relative error below
    REL_TOL_F32 (float32) or REL_TOL_F64 (float64)."""
    model, out = case["model"], case["out"]
    assert out[key].dtype == case["dtype"]  # x64 on / off really took effect
    errs, gaps = [], []
    for i in range(N_REF):
        ref = _reference(model["mm"], model["site_id"], model["ref_states"], i)
        assert np.all(np.isfinite(out[key][i]))
        errs.append(_rel_err(out[key][i].astype(np.float64), ref[key]))
        gaps.append(_rel_err(ref["tau"], ref["tau_cor"]))
    print(f"{case['name']} {key}: max rel err {max(errs):.3g} (tol {case['tol']:g}); "
          f"median Coriolis share {np.median(gaps):.3g}")
    assert max(errs) < case["tol"], errs
    # The Coriolis term is large enough for the comparison above to tell coriolis=True from
    # coriolis=False (in float64 at least, where the tolerance is tight).
    if case["dtype"] == np.float64:
        assert np.median(gaps) > 100 * case["tol"], gaps


@pytest.mark.parametrize("model_fx,out_fx", [("fr3", "fr3_f64"), ("harvest", "harvest_f64")])
def test_jacobian_and_gravity_match_c_mujoco(request, model_fx, out_fx):
    """2: site_jacobian == mj_jacSite (abs JAC_ABS_TOL m/rad) and gravity_torque == qfrc_bias at
    qvel = 0 (abs GRAV_ABS_TOL N m), float64, at N_REF random states."""
    model, out = request.getfixturevalue(model_fx), request.getfixturevalue(out_fx)
    assert out["jac"].dtype == np.float64
    jac_err = grav_err = 0.0
    for i in range(N_REF):
        ref = _reference(model["mm"], model["site_id"], model["ref_states"], i)
        jac_err = max(jac_err, float(np.max(np.abs(out["jac"][i] - ref["jac"]))))
        grav_err = max(grav_err, float(np.max(np.abs(out["grav"][i] - ref["grav"]))))
    print(f"{model_fx}: max |J - J_ref| {jac_err:.3g} m/rad, max |g - g_ref| {grav_err:.3g} N m")
    assert jac_err < JAC_ABS_TOL
    assert grav_err < GRAV_ABS_TOL


@pytest.mark.parametrize("model_fx,out_fx", [("fr3", "fr3_f64"), ("harvest", "harvest_f64")])
def test_null_space_torque_causes_no_task_acceleration(request, model_fx, out_fx):
    """3: with damping 0 (float64) the projected null torque n = osc(kp=kd=0, tau_null) -
    osc(kp=kd=0, 0) gives no site acceleration, ||J M^-1 n|| < NULL_REL_TOL ||J M^-1 tau_null||,
    and what the projection removed, tau_null - n, lies in the range of J^T (relative
    least-squares residual < NULL_REL_TOL). Together these fix n = (I - J^T Jbar^T) tau_null."""
    model, out = request.getfixturevalue(model_fx), request.getfixturevalue(out_fx)
    leak, off_range = [], []
    for i in range(N_REF):
        ref = _reference(model["mm"], model["site_id"], model["ref_states"], i)
        jac, mass = ref["jac"], ref["mass"]
        tau_null = model["ref_states"]["tau_null"][i]
        n = out["free_null"][i] - out["free_zero"][i]
        leak.append(np.linalg.norm(jac @ np.linalg.solve(mass, n))
                    / np.linalg.norm(jac @ np.linalg.solve(mass, tau_null)))
        removed = tau_null - n
        f, *_ = np.linalg.lstsq(jac.T, removed, rcond=None)
        off_range.append(np.linalg.norm(jac.T @ f - removed) / np.linalg.norm(tau_null))
    print(f"{model_fx}: max task-space leak {max(leak):.3g}, max off-range {max(off_range):.3g}")
    assert max(leak) < NULL_REL_TOL
    assert max(off_range) < NULL_REL_TOL


def _conditioning(ref: dict, damping=DAMPING) -> float:
    """cond(J M^-1 J^T + damping I): how much float rounding in Lambda is amplified."""
    a = ref["jac"] @ np.linalg.solve(ref["mass"], ref["jac"].T) + damping * np.eye(3)
    return float(np.linalg.cond(a))


def test_finite_at_and_near_singularity(fr3, fr3_f32, fr3_f64):
    """5: at an FR3 configuration where J loses rank (sigma_min / sigma_max < SINGULAR_REL_SIGMA)
    the damped OSC stays finite and float64 still equals the damped reference (rel
    REL_TOL_F64). Under jax.vmap over 4096 float32 states (the exactly singular one, 2046
    within 1e-8..1e-1 rad of it, q = 0 with q4 = -0.1518, random states) no output of the
    damped law is NaN or Inf, and on the near-singular rows the float32 relative error stays
    within SINGULAR_EPS_FACTOR * eps32 * cond(J M^-1 J^T + damping I), i.e. no worse than the
    conditioning that the damping leaves (cond ~ 3.6e5 at the singularity)."""
    mm, site_id = fr3["mm"], fr3["site_id"]
    sing = fr3["sing_states"]
    sigma = np.linalg.svd(_c_jacobian(mm, site_id, sing["q"][0]), compute_uv=False)
    sigma_up = np.linalg.svd(_c_jacobian(mm, site_id, sing["q"][1]), compute_uv=False)
    print(f"singular q {np.round(sing['q'][0], 4)}: sigma(J) {sigma} m/rad; "
          f"q = 0, q4 = -0.1518: sigma(J) {sigma_up} m/rad")
    assert sigma[-1] / sigma[0] < SINGULAR_REL_SIGMA
    assert np.array_equal(sing["q"][0], np.clip(sing["q"][0], *mm.jnt_range.T))  # within range

    ref = _reference(mm, site_id, sing, 0)
    err64 = _rel_err(fr3_f64["tau"][-1], ref["tau"])
    err64_cor = _rel_err(fr3_f64["tau_cor"][-1], ref["tau_cor"])
    print(f"singular state, float64 rel err {err64:.3g} (coriolis {err64_cor:.3g}); "
          f"|tau| {np.linalg.norm(ref['tau']):.3g} N m")
    assert np.all(np.isfinite(fr3_f64["tau"][-1]))
    assert err64 < REL_TOL_F64 and err64_cor < REL_TOL_F64

    assert fr3_f32["tau"].shape == (N_BATCH_F32_FR3, mm.nv)
    for key in (*OSC_KEYS, "jac", "grav"):
        bad = ~np.all(np.isfinite(fr3_f32[key]), axis=tuple(range(1, fr3_f32[key].ndim)))
        assert not bad.any(), (key, np.flatnonzero(bad)[:10])

    n_sing = len(sing["q"])
    rows = np.arange(N_REF, N_REF + n_sing)  # the singular batch inside the float32 batch
    np.testing.assert_array_equal(fr3["batch"]["q"][rows], sing["q"])
    eps32 = float(np.finfo(np.float32).eps)
    ratios, errs, norms = [], [], []
    for i, row in enumerate(rows):
        ref = _reference(mm, site_id, sing, i)
        errs.append(_rel_err(fr3_f32["tau"][row].astype(np.float64), ref["tau"]))
        ratios.append(errs[-1] / (eps32 * _conditioning(ref)))
        norms.append(np.linalg.norm(ref["tau"]))
    print(f"near-singular float32: rel err at singular {errs[0]:.3g}, max {max(errs):.3g}, "
          f"max err / (eps32 cond) {max(ratios):.3g}; max |tau_ref| {max(norms):.3g} N m")
    assert max(ratios) < SINGULAR_EPS_FACTOR, int(np.argmax(ratios))


def test_vmap_equals_per_state(fr3, fr3_f32):
    """6: rows of the vmapped float32 batch equal the unbatched jitted function's results:
    relative VMAP_REL_TOL on regular states; at the singular state and two near it, where
    rounding is amplified by the conditioning, within VMAP_SINGULAR_EPS_FACTOR * eps32 * cond."""
    mm, site_id = fr3["mm"], fr3["site_id"]
    eps32 = float(np.finfo(np.float32).eps)
    rows = {0: VMAP_REL_TOL, 1: VMAP_REL_TOL, 2: VMAP_REL_TOL}
    for i in (0, 2, 3):  # rows of sing_states: exactly singular, and two perturbed
        cond = _conditioning(_reference(mm, site_id, fr3["sing_states"], i))
        rows[N_REF + i] = VMAP_SINGULAR_EPS_FACTOR * eps32 * cond
    with jax.enable_x64(False):
        m = mjx.put_model(mm)
        single = jax.jit(_make_eval(m, site_id))
        worst = 0.0
        for row, tol in rows.items():
            args = [jnp.asarray(fr3["batch"][k][row]) for k in ("q", "qvel", "x_des", "tau_null", "kp")]
            out = single(*args)
            for key in (*OSC_KEYS, "jac", "grav"):
                got, want = fr3_f32[key][row], np.asarray(out[key])
                assert want.dtype == np.float32
                err = _rel_err(got.astype(np.float64), want.astype(np.float64))
                if tol == VMAP_REL_TOL:
                    worst = max(worst, err)
                else:
                    print(f"row {row} {key}: vmap vs single rel err {err:.3g} (tol {tol:.3g})")
                assert err < tol, (row, key, err, tol)
    print(f"regular rows: max vmap vs single rel err {worst:.3g} (tol {VMAP_REL_TOL:g})")
