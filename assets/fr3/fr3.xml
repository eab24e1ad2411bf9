<!-- mjx_harvest's own MJCF model of the Franka Research 3 (FR3) arm, 7 DOF, without hand.

     Written from Franka's published kinematic and inertial parameters as they appear in the
     MuJoCo Menagerie FR3 model (franka_fr3, Apache-2.0): the body frames (pos/quat), the
     inertials (pos, quat, mass, diaginertia), the joint axes and ranges, the joint damping,
     armature and frictionloss, and the attachment_site are the official values.

     What differs from the official model:
       * no meshes and no visual geoms: collision geometry is a few capsules per link, sized
         after the real links (about 0.06 m radius around the joint axes), geom group 3;
       * torque actuators (motor, gear 1) instead of position servos, limited to the FR3
         datasheet torques;
       * timestep 1 ms (the real FR3 control rate is 1 kHz), implicitfast integrator, no other
         solver settings (the tasks choose those).

     Units: m, rad, kg, kg m^2, N m, N m s/rad (damping). Frames are as in the official model:
     every link frame sits on its joint, joint axis = local z.
     The file is self-contained (no floor, lights or assets) so that task scenes can
     <include> it or load it with mujoco.MjSpec.from_file. -->
<mujoco model="fr3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <default>
    <default class="fr3">
      <!-- Joint defaults of the official model: viscous damping [N m s/rad], reflected rotor
           inertia (armature) [kg m^2] and dry friction [N m] of axes 1-4. -->
      <joint axis="0 0 1" damping="0.21" armature="0.195" frictionloss="1.137"/>
      <!-- FR3 datasheet joint torque limits [N m]: 87 for axes 1-4, 12 for axes 5-7. -->
      <motor gear="1" ctrllimited="true" forcelimited="true" ctrlrange="-87 87" forcerange="-87 87"/>
      <site size="0.005" rgba="0.9 0.6 0.1 0.5" group="4"/>
      <default class="fr3_wrist">
        <!-- Axes 5-7: smaller drives (armature 0.074 kg m^2; frictionloss set per joint). -->
        <joint armature="0.074"/>
        <motor ctrlrange="-12 12" forcerange="-12 12"/>
      </default>
      <default class="collision">
        <!-- Collision primitives: collide with scene geoms (contype=2 conaffinity=1) but not
             with each other (self-collision pairs are added by the tasks). mass 0 so that
             they never contribute to inertia (every moving body has an explicit inertial). -->
        <geom type="capsule" contype="1" conaffinity="2" group="3" condim="3" margin="0"
          mass="0" density="0" rgba="0.85 0.85 0.8 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- base: mounting frame of the robot. It and fr3_link0 are fixed to the world, so they
         carry no inertial (as in the official model; their mass has no dynamic effect). -->
    <body name="base" childclass="fr3">
      <body name="fr3_link0">
        <!-- Base housing with the rear connector bulge (-x). -->
        <geom name="fr3_link0_c0" class="collision" fromto="-0.095 0 0.075  0 0 0.075" size="0.075"/>

        <body name="fr3_link1" pos="0 0 0.333">
          <inertial pos="4.128e-07 -0.0181251 -0.0386036" quat="0.998098 -0.0605364 0.00380499 0.0110109"
            mass="2.92747" diaginertia="0.0239286 0.0227246 0.00610634"/>
          <joint name="fr3_joint1" range="-2.7437 2.7437" frictionloss="1.137"/>
          <!-- Shoulder column (down to 0.143 m above the base) and the -y half of the
               joint-2 hub. -->
          <geom name="fr3_link1_c0" class="collision" fromto="0 0 -0.13  0 0 -0.02" size="0.06"/>
          <geom name="fr3_link1_c1" class="collision" fromto="0 -0.06 0  0 0 0" size="0.06"/>

          <body name="fr3_link2" quat="1 -1 0 0">
            <inertial pos="0.00318289 -0.0743222 0.00881461" quat="0.502599 0.584437 -0.465998 0.434366"
              mass="2.93554" diaginertia="0.0629567 0.0411924 0.0246371"/>
            <joint name="fr3_joint2" range="-1.7837 1.7837" frictionloss="1.137"/>
            <!-- +y half of the joint-2 hub (local +z) and the lower upper arm (local -y). -->
            <geom name="fr3_link2_c0" class="collision" fromto="0 0 0  0 0 0.06" size="0.06"/>
            <geom name="fr3_link2_c1" class="collision" fromto="0 0 0  0 -0.17 0" size="0.06"/>

            <body name="fr3_link3" pos="0 -0.316 0" quat="1 1 0 0">
              <inertial pos="0.0407016 -0.00482006 -0.0289731" quat="0.921025 -0.244161 0.155272 0.260745"
                mass="2.2449" diaginertia="0.0267409 0.0189869 0.0171587"/>
              <joint name="fr3_joint3" range="-2.9007 2.9007" frictionloss="1.137"/>
              <!-- Upper upper arm along the joint-3 axis, and the +y half of the elbow hub on
                   the joint-4 axis (offset 0.0825 m in x). -->
              <geom name="fr3_link3_c0" class="collision" fromto="0 0 -0.15  0 0 -0.05" size="0.06"/>
              <geom name="fr3_link3_c1" class="collision" fromto="0.0825 0 0  0.0825 0.06 0" size="0.055"/>

              <body name="fr3_link4" pos="0.0825 0 0" quat="1 1 0 0">
                <inertial pos="-0.0459101 0.0630493 -0.00851879" quat="0.438018 0.803311 0.00937812 0.403414"
                  mass="2.6156" diaginertia="0.05139 0.0372717 0.0160047"/>
                <joint name="fr3_joint4" range="-3.0421 -0.1518" frictionloss="1.137"/>
                <!-- Other half of the elbow hub (local +z) and the elbow piece running back
                     0.0825 m onto the joint-5 axis, towards the forearm. -->
                <geom name="fr3_link4_c0" class="collision" fromto="0 0 0  0 0 0.06" size="0.055"/>
                <geom name="fr3_link4_c1" class="collision" fromto="0 0 0  -0.0825 0.1 0" size="0.055"/>

                <body name="fr3_link5" pos="-0.0825 0.384 0" quat="1 -1 0 0">
                  <inertial pos="-0.00160396 0.0292536 -0.0972966" quat="0.919031 0.125604 0.0751531 -0.366003"
                    mass="2.32712" diaginertia="0.0579335 0.0449144 0.0130634"/>
                  <joint name="fr3_joint5" class="fr3_wrist" range="-2.8065 2.8065" frictionloss="0.763"/>
                  <!-- Forearm: thick lower tube on the joint-5 axis, then the slimmer strut offset
                       in +y up to the joint-6 hub. -->
                  <geom name="fr3_link5_c0" class="collision" fromto="0 0 -0.29  0 0 -0.2" size="0.06"/>
                  <geom name="fr3_link5_c1" class="collision" fromto="0 0.06 -0.16  0 0.08 0" size="0.05"/>

                  <body name="fr3_link6" quat="1 1 0 0">
                    <inertial pos="0.0597131 -0.0410295 -0.0101693" quat="0.621301 0.552665 0.510011 0.220081"
                      mass="1.81704" diaginertia="0.0175039 0.0161123 0.00193529"/>
                    <joint name="fr3_joint6" class="fr3_wrist" range="0.5445 4.5169" frictionloss="0.44"/>
                    <!-- Joint-6 hub (local z) and the wrist piece out to the joint-7 drive, which
                         sits 0.088 m along local x, behind the flange. -->
                    <geom name="fr3_link6_c0" class="collision" fromto="0 0 -0.02  0 0 0.03" size="0.05"/>
                    <geom name="fr3_link6_c1" class="collision" fromto="0 0 0  0.088 0.035 0" size="0.05"/>

                    <body name="fr3_link7" pos="0.088 0 0" quat="1 1 0 0">
                      <inertial pos="0.00452258 0.00862619 -0.0161633" quat="0.727579 0.0978688 -0.24906 0.63168"
                        mass="0.627143" diaginertia="0.000223836 0.000223642 5.64132e-07"/>
                      <joint name="fr3_joint7" class="fr3_wrist" range="-3.0159 3.0159" frictionloss="0.248"/>
                      <!-- Flange body around the joint-7 axis; its tip ends at the flange face
                           (z = 0.107 m). -->
                      <geom name="fr3_link7_c0" class="collision" fromto="0 0 -0.03  0 0 0.062" size="0.045"/>
                      <!-- Flange face: where end effectors are mounted. -->
                      <site name="attachment_site" pos="0 0 0.107"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Joint torques [N m], limits from the FR3 datasheet (classes above). -->
    <motor name="fr3_joint1" joint="fr3_joint1" class="fr3"/>
    <motor name="fr3_joint2" joint="fr3_joint2" class="fr3"/>
    <motor name="fr3_joint3" joint="fr3_joint3" class="fr3"/>
    <motor name="fr3_joint4" joint="fr3_joint4" class="fr3"/>
    <motor name="fr3_joint5" joint="fr3_joint5" class="fr3_wrist"/>
    <motor name="fr3_joint6" joint="fr3_joint6" class="fr3_wrist"/>
    <motor name="fr3_joint7" joint="fr3_joint7" class="fr3_wrist"/>
  </actuator>
</mujoco>
