"""The harvest scene: the FR3 with a hand, a fruit, and branches and leaves around it.

``build_model`` compiles the scene once on the host (every obstacle a mocap body, so one
compiled model serves every layout); ``sample_layout`` draws a random layout in JAX for a
new episode, as mocap positions and orientations.
"""

import math

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct

from mjx_harvest.assets import asset_path

TCP_SITE = "harvest_tcp"
FRUIT_BODY = "fruit"
FRUIT_RADIUS_M = 0.035
# Franka Hand, simplified: 0.73 kg, flange to fingertip centre 0.1034 m (Franka's datasheet).
HAND_MASS_KG = 0.73
HAND_TCP_OFFSET_M = 0.1034
BRANCH_RADIUS_M = 0.015
BRANCH_HALF_LENGTH_M = 0.15
LEAF_HALF_SIZE_M = (0.04, 0.025, 0.002)
STEM_TILT_RAD = 0.8
# Robot geoms (first collision geom of each body) checked against each other.
SELF_COLLISION_BODIES = (("hand", "fr3_link7", "fr3_link6"), ("fr3_link0", "fr3_link1", "fr3_link2"))
ROBOT_BITS = dict(contype=1, conaffinity=2)
SCENE_BITS = dict(contype=2, conaffinity=1)
# What a collision is counted as, by the geom the robot touches; a robot-robot pair is "self".
COLLISION_KINDS = ("self", "floor", "stem", "branch", "leaf")


def _add_hand(spec: mujoco.MjSpec) -> None:
    """A simplified Franka Hand on the flange: palm capsule, two finger capsules, TCP site."""
    flange = spec.site("attachment_site")
    yaw = -math.pi / 4  # the hand sits at -45 degrees about the flange axis, as on the FR3
    hand = spec.body("fr3_link7").add_body(name="hand", pos=flange.pos)
    hand.quat = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    hand.mass = HAND_MASS_KG
    hand.ipos = [0.0, 0.0, 0.03]
    hand.inertia = [0.0025, 0.0010, 0.0017]  # kg m^2, a 0.2 x 0.06 x 0.07 m box of 0.73 kg
    hand.explicitinertial = True
    capsule = mujoco.mjtGeom.mjGEOM_CAPSULE
    hand.add_geom(name="hand_palm", type=capsule, size=[0.03, 0, 0],
                  fromto=[0, -0.075, 0.035, 0, 0.075, 0.035], **ROBOT_BITS)
    for side, y in (("left", 0.045), ("right", -0.045)):
        hand.add_geom(name=f"hand_finger_{side}", type=capsule, size=[0.01, 0, 0],
                      fromto=[0, y, 0.07, 0, y, 0.1], **ROBOT_BITS)
    hand.add_site(name=TCP_SITE, pos=[0.0, 0.0, HAND_TCP_OFFSET_M])


def _first_collision_geom(body: mujoco.MjsBody) -> mujoco.MjsGeom:
    for geom in body.geoms:
        if geom.contype or geom.conaffinity:
            if not geom.name:
                geom.name = f"{body.name}_collision"
            return geom
    raise ValueError(f"body {body.name!r} has no collision geom")


def _add_self_collision_pairs(spec: mujoco.MjSpec) -> None:
    distal, proximal = SELF_COLLISION_BODIES
    for a in distal:
        for b in proximal:
            pair = spec.add_pair()
            pair.geomname1 = _first_collision_geom(spec.body(a)).name
            pair.geomname2 = _first_collision_geom(spec.body(b)).name


def _add_obstacles(spec: mujoco.MjSpec, n_branches: int, n_leaves: int) -> None:
    """Parks ``n_branches`` capsules and ``n_leaves`` thin boxes as mocap bodies."""
    for i in range(n_branches):
        body = spec.worldbody.add_body(name=f"branch{i}", mocap=True, pos=[0, 0, -1])
        body.add_geom(name=f"branch{i}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                      size=[BRANCH_RADIUS_M, BRANCH_HALF_LENGTH_M, 0],
                      rgba=[0.45, 0.3, 0.15, 1], **SCENE_BITS)
    for i in range(n_leaves):
        body = spec.worldbody.add_body(name=f"leaf{i}", mocap=True, pos=[0, 0, -1])
        body.add_geom(name=f"leaf{i}", type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=list(LEAF_HALF_SIZE_M), rgba=[0.2, 0.6, 0.2, 1], **SCENE_BITS)


def mocap_names(n_branches: int, n_leaves: int) -> list[str]:
    """Mocap body names in the order of ``sample_layout``'s rows."""
    return [FRUIT_BODY] + [f"branch{i}" for i in range(n_branches)] + [f"leaf{i}" for i in range(n_leaves)]


def build_model(n_branches: int, n_leaves: int, broad_phase_pairs: int = -1) -> mujoco.MjModel:
    """Compiles the harvest scene with ``n_branches`` branches and ``n_leaves`` leaves; MJX
    sends only the ``broad_phase_pairs`` candidate pairs of each collision function whose
    bounding spheres are closest to the narrow phase (its ``max_geom_pairs``; -1: every
    pair). C MuJoCo ignores it."""
    spec = mujoco.MjSpec.from_file(str(asset_path("harvest", "scene.xml")))
    spec.add_numeric(name="max_geom_pairs", data=[broad_phase_pairs])
    _add_hand(spec)
    _add_self_collision_pairs(spec)
    _add_obstacles(spec, n_branches, n_leaves)
    model = spec.compile()
    bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in mocap_names(n_branches, n_leaves)]
    if list(model.body_mocapid[bodies]) != list(range(len(bodies))):
        raise RuntimeError("mocap bodies are not in sample_layout's order")
    return model


def geom_kinds(model: mujoco.MjModel) -> np.ndarray:
    """[ngeom] int, the index in ``COLLISION_KINDS`` of each geom: the scene's by name
    (branch 0 is the fruit's stem), every robot geom 0 ("self"). A contact pair counts as
    the larger of its two geoms' kinds."""
    kinds = np.zeros(model.ngeom, np.int32)
    for i in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or ""
        kind = "stem" if name == "branch0" else name.rstrip("0123456789")  # floor, branch3, leaf0
        if kind in COLLISION_KINDS[1:]:
            kinds[i] = COLLISION_KINDS.index(kind)
    return kinds


@struct.dataclass
class Layout:
    """One episode's scene: fruit [3] (m), mocap_pos [nmocap, 3], mocap_quat [nmocap, 4]."""

    fruit_pos: jax.Array
    mocap_pos: jax.Array
    mocap_quat: jax.Array


def quat_z_to(direction: jax.Array) -> jax.Array:
    """[4] unit quaternion (w, x, y, z) turning the z axis onto the line of ``direction``.

    A capsule is symmetric, so the direction is flipped to z >= 0 first.
    """
    v = direction / jnp.linalg.norm(direction)
    v = jnp.where(v[2] < 0, -v, v)
    q = jnp.array([1.0 + v[2], -v[1], v[0], 0.0])
    return q / jnp.linalg.norm(q)


def _unit(key: jax.Array, shape=(3,)) -> jax.Array:
    v = jax.random.normal(key, shape)
    return v / jnp.linalg.norm(v, axis=-1, keepdims=True)


def _biased_unit(key: jax.Array, n: int, toward: jax.Array, bias: float) -> jax.Array:
    """[n, 3] random unit vectors pulled toward the unit vector ``toward`` by ``bias``."""
    v = _unit(key, (n, 3)) + bias * toward
    return v / jnp.linalg.norm(v, axis=-1, keepdims=True)


def sample_layout(
    key: jax.Array,
    fruit_low: jax.Array,
    fruit_high: jax.Array,
    n_branches: int,
    n_leaves: int,
    branch_gap_m: tuple[float, float],
    leaf_gap_m: tuple[float, float],
    canopy_key: jax.Array | None = None,
) -> Layout:
    """A random layout: the fruit uniform in the box [fruit_low, fruit_high] (m).

    The canopy has a structure an agent can learn without seeing it: branch 0 is the stem,
    rising from the top of the fruit, tilted up to ``STEM_TILT_RAD`` about x and y; the other branches pass behind
    the fruit (mostly on its far side from the robot), at a distance in ``branch_gap_m``
    (axis to fruit centre) and at right angles to the line joining them; the leaves hang
    mostly above the fruit, their centres at a distance in ``leaf_gap_m``, in random
    orientations. So the way in from the front and below is usually clear, from above it
    is not. Mocap rows are ordered fruit, branches, leaves, as ``build_model`` adds them.

    ``canopy_key``, when given, draws the canopy instead of ``key``, which then places only
    the fruit: the same key gives the same stem, leaves and gaps around every fruit (the
    side branches still turn with the fruit's direction from the robot).
    """
    k_fruit, *canopy_keys = jax.random.split(key, 8)
    if canopy_key is not None:
        canopy_keys = jax.random.split(canopy_key, 7)
    k_stem, k_dir, k_axis, k_gap, k_leaf, k_leaf_gap, k_leaf_rot = canopy_keys
    fruit = jax.random.uniform(k_fruit, (3,), minval=fruit_low, maxval=fruit_high)
    away = jnp.array([fruit[0], fruit[1], 0.0]) / jnp.linalg.norm(fruit[:2])

    tilt = jax.random.uniform(k_stem, (2,), minval=-STEM_TILT_RAD, maxval=STEM_TILT_RAD)
    stem_dir = jnp.array([jnp.sin(tilt[0]), jnp.sin(tilt[1]), 1.0])
    stem_dir = stem_dir / jnp.linalg.norm(stem_dir)
    stem_pos = fruit + stem_dir * (FRUIT_RADIUS_M + BRANCH_HALF_LENGTH_M)

    n_side = n_branches - 1
    offsets = _biased_unit(k_dir, n_side, away, 1.5)
    axes = jnp.cross(offsets, _unit(k_axis, (n_side, 3)))  # at right angles to the offset
    gaps = jax.random.uniform(k_gap, (n_side, 1), minval=branch_gap_m[0], maxval=branch_gap_m[1])
    side_pos = fruit + offsets * gaps

    leaf_dirs = _biased_unit(k_leaf, n_leaves, jnp.array([0.0, 0.0, 1.0]), 1.2)
    leaf_gaps = jax.random.uniform(k_leaf_gap, (n_leaves, 1), minval=leaf_gap_m[0], maxval=leaf_gap_m[1])
    leaf_pos = fruit + leaf_dirs * leaf_gaps
    leaf_quat = _unit(k_leaf_rot, (n_leaves, 4))

    mocap_pos = jnp.concatenate([fruit[None], stem_pos[None], side_pos, leaf_pos])
    branch_quat = jnp.concatenate([quat_z_to(stem_dir)[None], jax.vmap(quat_z_to)(axes)])
    mocap_quat = jnp.concatenate([jnp.array([[1.0, 0, 0, 0]]), branch_quat, leaf_quat])
    return Layout(fruit_pos=fruit, mocap_pos=mocap_pos, mocap_quat=mocap_quat)
