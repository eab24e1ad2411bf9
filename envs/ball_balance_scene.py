"""The ball_balance scene: the Gen3 with a plate on its wrist, a ping-pong ball and a brick.

``build_model`` compiles it once on the host: ``assets/ball_balance/scene.xml`` (the arm,
the ball, the brick) plus, added here, the plate on the bracelet and the contact pairs;
then it stands the brick on the floor where the sweep of joint 1 carries the plate over it.

Held posture ``HOLD_QPOS`` (rad): joints 3 and 5 at 0 put the axes of joints 2, 4 and 6 in
parallel (horizontal), and q2 + q4 + q6 = pi/2 points the tool flange horizontally away
from the base, 0.28 m above the floor, 0.5 m out. The plate (0.25 x 0.25 x 0.005 m, 0.2 kg) is held
with its centre 0.16 m beyond the flange on the flange axis and its normal at right angles
to it, so that at ``HOLD_QPOS`` it is level: joint 6 then pitches it (about a horizontal
axis across the arm, raising or lowering its far edge) and joint 7 rolls it (about the
flange axis). Plate frame: x along the flange axis away from the arm, z the plate's normal
(up when level), origin at the plate's centre.

The brick (0.08 x 0.08 x 0.3 m) stands at the azimuth ``brick_azimuth_rad`` that joint 1
sweeps through, under the plate's far edge: it reaches ``brick_reach_m`` in from that edge,
and its top rises ``brick_overlap_m`` above the underside of the plate held level at
``HOLD_QPOS`` (the plate's underside is 0.279 m above the floor, so a brick standing on
the floor would overlap it by 2.1 cm; a smaller overlap sinks the brick's foot into the
floor, which nothing touches), so a level plate runs into it. Raising the far
edge by pitching (joint 6) clears it; rolling (joint 7) alone does not, as the brick
passes under the plate's middle too.
"""

import math

import mujoco
import numpy as np

from mjx_harvest.assets import asset_path

# Joints 1-7 (rad); joint 1 is where the sweep starts.
HOLD_QPOS = (0.0, 0.75, 0.0, 2.25, 0.0, math.pi / 2 - 3.0, 0.0)

PLATE_BODY = "plate"
PLATE_GEOM = "plate"
PLATE_SITE = "plate_centre"
PLATE_HALF_SIZE_M = (0.125, 0.125, 0.0025)
PLATE_MASS_KG = 0.2
PLATE_OFFSET_M = 0.16  # tool flange to plate centre, along the flange axis
BALL_BODY = "ball"
BALL_GEOM = "ball"
BRICK_BODY = "brick"
BRICK_GEOM = "brick"
BRICK_HALF_SIZE_M = (0.04, 0.04, 0.15)
# Ball-plate contact: 4 ms time constant (2 physics steps), critically damped; friction
# 0.5 (the paper's static coefficient; MuJoCo has one sliding coefficient).
BALL_SOLREF = (0.004, 1.0)
BALL_FRICTION = (0.5, 0.005, 0.0001)


def _plate_inertia(mass: float, half: tuple) -> list:
    """Principal moments [3] (kg m^2) of a solid box of ``mass`` and half-sizes ``half``."""
    a, b, c = (2 * h for h in half)
    return [mass / 12 * (b * b + c * c), mass / 12 * (a * a + c * c), mass / 12 * (a * a + b * b)]


def _add_plate(spec: mujoco.MjSpec) -> None:
    """The plate on the bracelet: x = flange axis outward, z = bracelet -x (level at q7 = 0)."""
    flange = spec.site("pinch_site")
    plate = spec.body("bracelet_link").add_body(name=PLATE_BODY)
    plate.pos = [flange.pos[0], flange.pos[1], flange.pos[2] - PLATE_OFFSET_M]
    # Columns (x, y, z) = (-z, -y, -x) of the bracelet: half a turn about (1, 0, -1)/sqrt 2.
    plate.quat = [0.0, math.sqrt(0.5), 0.0, -math.sqrt(0.5)]
    plate.mass = PLATE_MASS_KG
    plate.inertia = _plate_inertia(PLATE_MASS_KG, PLATE_HALF_SIZE_M)
    plate.explicitinertial = True
    plate.add_geom(name=PLATE_GEOM, type=mujoco.mjtGeom.mjGEOM_BOX, size=list(PLATE_HALF_SIZE_M),
                   rgba=[0.8, 0.8, 0.85, 1], contype=0, conaffinity=0, mass=0)
    plate.add_site(name=PLATE_SITE)


def _robot_collision_geoms(spec: mujoco.MjSpec) -> list[str]:
    """Names of the arm's collision capsules (contype 1) and of the plate."""
    names = [g.name for g in spec.geoms if g.contype == 1]
    return names + [PLATE_GEOM]


def _add_pairs(spec: mujoco.MjSpec) -> None:
    ball = spec.add_pair(geomname1=BALL_GEOM, geomname2=PLATE_GEOM, condim=3)
    ball.solref = list(BALL_SOLREF)
    slide, spin, roll = BALL_FRICTION
    ball.friction = [slide, slide, spin, roll, roll]
    for name in _robot_collision_geoms(spec):
        # Frictionless (one constraint row each): a touch ends the episode, so the brick
        # only needs to be detected and to push back, not to hold by friction.
        spec.add_pair(geomname1=BRICK_GEOM, geomname2=name, condim=1)


def _plate_underside_m(model: mujoco.MjModel) -> float:
    """Height (m) of the underside of the plate held level at HOLD_QPOS."""
    data = mujoco.MjData(model)
    data.qpos[:len(HOLD_QPOS)] = HOLD_QPOS
    mujoco.mj_kinematics(model, data)
    return float(data.xpos[model.body(PLATE_BODY).id][2] - PLATE_HALF_SIZE_M[2])


def brick_position(model: mujoco.MjModel, azimuth_rad: float, reach_m: float, overlap_m: float) -> np.ndarray:
    """[3] brick centre (m): under the far edge of the level plate, reaching ``reach_m`` in
    from that edge when joint 1 is at ``azimuth_rad``, its top ``overlap_m`` above the
    plate's underside."""
    data = mujoco.MjData(model)
    data.qpos[:len(HOLD_QPOS)] = HOLD_QPOS
    data.qpos[0] = azimuth_rad
    mujoco.mj_kinematics(model, data)
    plate = model.body(PLATE_BODY).id
    outward = data.xmat[plate].reshape(3, 3)[:, 0]
    centre = data.xpos[plate] + outward * (PLATE_HALF_SIZE_M[0] + BRICK_HALF_SIZE_M[0] - reach_m)
    return np.array([centre[0], centre[1], _plate_underside_m(model) + overlap_m - BRICK_HALF_SIZE_M[2]])


def build_model(brick_azimuth_rad: float, brick_reach_m: float, brick_overlap_m: float) -> mujoco.MjModel:
    """Compiles the scene with the brick placed by ``brick_position``."""
    spec = mujoco.MjSpec.from_file(str(asset_path("ball_balance", "scene.xml")))
    _add_plate(spec)
    _add_pairs(spec)
    model = spec.compile()
    model.body_pos[model.body(BRICK_BODY).id] = brick_position(model, brick_azimuth_rad, brick_reach_m,
                                                               brick_overlap_m)
    return model


def brick_overlap_m(model: mujoco.MjModel) -> float:
    """How far (m) the brick's top rises above the underside of the plate held at HOLD_QPOS."""
    return float(model.body_pos[model.body(BRICK_BODY).id][2] + BRICK_HALF_SIZE_M[2] - _plate_underside_m(model))
