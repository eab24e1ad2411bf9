<!-- mjx_harvest: the fixed part of the ball_balance scene (DESIGN.md §3.3). The Gen3 comes
     from ../gen3/gen3.xml; envs/ball_balance_scene.py adds the plate on the wrist, places
     the brick and adds the contact pairs.

     Collisions: the ball and the brick have contype=conaffinity=0 and every contact is an
     explicit <pair> (added in Python): ball with plate, brick with the plate and with every
     arm capsule. The arm's capsules (contype 1, conaffinity 2) never collide with each
     other, so these are the only contacts MJX computes. -->
<mujoco model="ball_balance">
  <include file="../gen3/gen3.xml"/>
  <!-- 2 ms steps: five per 10 ms agent period; the ball-plate contact's time constant
       (4 ms, set on its pair) is the smallest MuJoCo recommends at this step (2 dt). One
       ball contact and a penetrating brick ends the episode, so few solver iterations. -->
  <option timestep="0.002" iterations="4" ls_iterations="6"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <!-- Visual floor only: the brick stands on it, the ball never reaches it in an episode. -->
    <geom name="floor" type="plane" size="1.5 1.5 0.05" rgba="0.35 0.3 0.25 1" contype="0" conaffinity="0"/>
    <body name="ball" pos="0.6 0 0.5">
      <freejoint name="ball"/>
      <!-- Ping-pong ball: 2.7 g, radius 0.02 m, a thin shell: I = 2/3 m r^2 = 7.2e-7 kg m^2. -->
      <inertial pos="0 0 0" mass="0.0027" diaginertia="7.2e-7 7.2e-7 7.2e-7"/>
      <geom name="ball" type="sphere" size="0.02" rgba="1 0.55 0.1 1" contype="0" conaffinity="0"/>
    </body>
    <!-- The brick, 0.08 x 0.08 x 0.3 m standing on the floor; density 1000 kg/m^3 (1.92 kg,
         the paper's Table 1). Static (mocap), as the paper's obstacle; the Python side
         sets its position. -->
    <body name="brick" mocap="true" pos="0 0 -1">
      <geom name="brick" type="box" size="0.04 0.04 0.15" density="1000" rgba="0.55 0.2 0.15 1"
        contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
