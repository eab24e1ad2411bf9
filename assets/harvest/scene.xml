<!-- mjx_harvest: the fixed part of the harvest scene. The FR3 comes from ../fr3/fr3.xml;
     the harvest task (envs/harvest_scene.py) adds the hand, self-collision pairs and the
     branches and leaves, all mocap bodies so that one compiled model serves every layout.
     Collision bits: robot geoms contype=1 conaffinity=2, scene geoms contype=2
     conaffinity=1, so the robot collides with the scene and scene geoms never with each
     other. -->
<mujoco model="harvest">
  <include file="../fr3/fr3.xml"/>
  <!-- Few solver iterations, as the Menagerie's MJX FR3 model: with at most 8 contacts and
       the arm's joint limits and friction the Newton solver converges in a few; the default
       (100) lets one hard env hold a whole batch in MJX's solver loop. -->
  <option iterations="3" ls_iterations="5"/>
  <custom>
    <!-- MJX keeps only the 8 most penetrating of the ~230 candidate contacts: any
         penetration is still among them (the episode ends on it), and the constraint solver
         handles 8 contacts instead of all candidates. -->
    <numeric name="max_contact_points" data="8"/>
  </custom>
  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="2 2 0.05" rgba="0.35 0.3 0.25 1" contype="2" conaffinity="1"/>
    <body name="fruit" mocap="true" pos="0.5 0 0.5">
      <!-- The fruit never collides: harvesting is the hand's tool point reaching it. -->
      <geom name="fruit" type="sphere" size="0.035" rgba="0.85 0.1 0.1 1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
