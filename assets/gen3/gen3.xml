<!-- mjx_harvest's own MJCF model of the Kinova Gen3 arm, 7 DOF, without gripper.

     Written from the kinematic and inertial parameters of Kinova's kortex_description Gen3
     URDF as they appear in the MuJoCo Menagerie Gen3 model (kinova_gen3, BSD-3-Clause): the
     body frames (pos/quat), the inertials (pos, quat, mass, diaginertia), the joint axes and
     ranges (joints 1, 3, 5 and 7 are continuous) and the pinch_site are the official values.

     What differs from the official model:
       * no meshes and no visual geoms: collision geometry is one capsule per link along the
         link, 0.05 m radius for the large actuators and 0.045 m for the wrist, geom group 3;
       * torque actuators (motor, gear 1) instead of position servos, limited to the effort
         limits of the kortex_description URDF;
       * timestep 1 ms, implicitfast integrator.
     Like the official model, the joints have no damping, armature or frictionloss (the
     reference gives none, so none is invented here).

     Units: m, rad, kg, kg m^2, N m. Every link frame sits on its joint, joint axis = local z.
     The file is self-contained (no floor, lights or assets) so that task scenes can
     <include> it or load it with mujoco.MjSpec.from_file. -->
<mujoco model="gen3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <default>
    <default class="gen3">
      <joint axis="0 0 1"/>
      <site size="0.005" rgba="0.9 0.6 0.1 0.5" group="4"/>
      <!-- Effort limits [N m] of kortex_description's Gen3 URDF: 39 for the large actuators
           (joints 1-4), 9 for the small ones (joints 5-7). -->
      <default class="large_actuator">
        <motor gear="1" ctrllimited="true" forcelimited="true" ctrlrange="-39 39" forcerange="-39 39"/>
      </default>
      <default class="small_actuator">
        <motor gear="1" ctrllimited="true" forcelimited="true" ctrlrange="-9 9" forcerange="-9 9"/>
      </default>
      <default class="collision">
        <!-- Collision primitives: collide with scene geoms (contype=2 conaffinity=1) but not
             with each other (self-collision pairs are added by the tasks). mass 0 so that
             they never contribute to inertia (every body has an explicit inertial). -->
        <geom type="capsule" contype="1" conaffinity="2" group="3" condim="3" margin="0"
          mass="0" density="0" rgba="0.6 0.6 0.65 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base_link" childclass="gen3">
      <inertial pos="-0.000648 -0.000166 0.084487" quat="0.999294 0.00139618 -0.0118387 0.035636"
        mass="1.697" diaginertia="0.00462407 0.00449437 0.00207755"/>
      <!-- Base with actuator 1: 0 to 0.155 m. -->
      <geom name="base_link_c0" class="collision" fromto="0 0 0.05  0 0 0.105" size="0.05"/>

      <body name="shoulder_link" pos="0 0 0.15643" quat="0 1 0 0">
        <inertial pos="-2.3e-05 -0.010364 -0.07336" quat="0.707051 0.0451246 -0.0453544 0.704263"
          mass="1.3773" diaginertia="0.00488868 0.00457 0.00135132"/>
        <joint name="joint_1"/>
        <!-- Shoulder up to (and around) actuator 2. -->
        <geom name="shoulder_link_c0" class="collision" fromto="0 0 -0.02  0 0.005375 -0.12838" size="0.05"/>

        <body name="half_arm_1_link" pos="0 0.005375 -0.12838" quat="1 1 0 0">
          <inertial pos="-4.4e-05 -0.09958 -0.013278" quat="0.482348 0.516286 -0.516862 0.483366"
            mass="1.1636" diaginertia="0.0113017 0.011088 0.00102532"/>
          <joint name="joint_2" range="-2.24 2.24"/>
          <geom name="half_arm_1_link_c0" class="collision" fromto="0 0 0  0 -0.21038 -0.006375" size="0.05"/>

          <body name="half_arm_2_link" pos="0 -0.21038 -0.006375" quat="1 -1 0 0">
            <inertial pos="-4.4e-05 -0.006641 -0.117892" quat="0.706144 0.0213722 -0.0209128 0.707437"
              mass="1.1636" diaginertia="0.0111633 0.010932 0.00100671"/>
            <joint name="joint_3"/>
            <geom name="half_arm_2_link_c0" class="collision" fromto="0 0 0  0 0.006375 -0.21038" size="0.05"/>

            <body name="forearm_link" pos="0 0.006375 -0.21038" quat="1 1 0 0">
              <inertial pos="-1.8e-05 -0.075478 -0.015006" quat="0.483678 0.515961 -0.515859 0.483455"
                mass="0.9302" diaginertia="0.00834839 0.008147 0.000598606"/>
              <joint name="joint_4" range="-2.57 2.57"/>
              <geom name="forearm_link_c0" class="collision" fromto="0 0 0  0 -0.20843 -0.006375" size="0.05"/>

              <body name="spherical_wrist_1_link" pos="0 -0.20843 -0.006375" quat="1 -1 0 0">
                <inertial pos="1e-06 -0.009432 -0.063883" quat="0.703558 0.0707492 -0.0707492 0.703558"
                  mass="0.6781" diaginertia="0.00165901 0.001596 0.000346988"/>
                <joint name="joint_5"/>
                <geom name="spherical_wrist_1_link_c0" class="collision" fromto="0 0 0  0 0.00017505 -0.10593" size="0.045"/>

                <body name="spherical_wrist_2_link" pos="0 0.00017505 -0.10593" quat="1 1 0 0">
                  <inertial pos="1e-06 -0.045483 -0.00965" quat="0.44426 0.550121 -0.550121 0.44426"
                    mass="0.6781" diaginertia="0.00170087 0.001641 0.00035013"/>
                  <joint name="joint_6" range="-2.09 2.09"/>
                  <geom name="spherical_wrist_2_link_c0" class="collision" fromto="0 0 0  0 -0.10593 -0.00017505" size="0.045"/>

                  <body name="bracelet_link" pos="0 -0.10593 -0.00017505" quat="1 -1 0 0">
                    <inertial pos="0.000281 0.011402 -0.029798" quat="0.394358 0.596779 -0.577293 0.393789"
                      mass="0.5" diaginertia="0.000657336 0.000587019 0.000320645"/>
                    <joint name="joint_7"/>
                    <!-- Bracelet (interface module); the capsule tip ends at the tool flange
                         (z = -0.061525 m, where the pinch_site is). -->
                    <geom name="bracelet_link_c0" class="collision" fromto="0 0 0  0 0 -0.016525" size="0.045"/>
                    <site name="pinch_site" pos="0 0 -0.061525" quat="0 1 0 0"/>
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
    <!-- Joint torques [N m], limits from kortex_description's Gen3 URDF (classes above). -->
    <motor name="joint_1" joint="joint_1" class="large_actuator"/>
    <motor name="joint_2" joint="joint_2" class="large_actuator"/>
    <motor name="joint_3" joint="joint_3" class="large_actuator"/>
    <motor name="joint_4" joint="joint_4" class="large_actuator"/>
    <motor name="joint_5" joint="joint_5" class="small_actuator"/>
    <motor name="joint_6" joint="joint_6" class="small_actuator"/>
    <motor name="joint_7" joint="joint_7" class="small_actuator"/>
  </actuator>
</mujoco>
