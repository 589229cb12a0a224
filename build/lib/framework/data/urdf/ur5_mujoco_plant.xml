<!-- Written by demos/make_mujoco_plant.py from the UR5 of example-robot-data: links 15 % heavier, armature [0.4, 0.4, 0.4, 0.1, 0.1, 0.1] kg m2, damping 1.0 N m s/rad, friction loss 0.5 N m, joints renamed joint1..joint6. -->
<mujoco model="ur5">
  <compiler angle="radian"/>

  <option timestep="0.0001" integrator="implicitfast"/>

  <worldbody>
    <body name="shoulder_link" pos="0 0 0.089159">
      <inertial pos="0 0 0" quat="0.707107 0 0.707107 0" mass="4.255" diaginertia="0.007659 0.0118076 0.0118076"/>
      <joint name="joint1" range="-6.28319 6.28319" actuatorfrcrange="-150 150" armature="0.4" damping="1" frictionloss="0.5"/>
      <body name="upper_arm_link" pos="0 0.13585 0" quat="0.707107 0 0.707107 0">
        <inertial pos="0 0 0.28" quat="0.707107 0 0.707107 0" mass="9.65195" diaginertia="0.0173735 0.260924 0.260924"/>
        <joint name="joint2" range="-6.28319 6.28319" actuatorfrcrange="-150 150" armature="0.4" damping="1" frictionloss="0.5" axis="0 1 0"/>
        <body name="forearm_link" pos="0 -0.1197 0.425">
          <inertial pos="0 0 0.25" quat="0.707107 0 0.707107 0" mass="2.61625" diaginertia="0.00470925 0.0568598 0.0568598"/>
          <joint name="joint3" range="-3.14159 3.14159" actuatorfrcrange="-150 150" armature="0.4" damping="1" frictionloss="0.5" axis="0 1 0"/>
          <body name="wrist_1_link" pos="0 0 0.39225" quat="0.707107 0 0.707107 0">
            <inertial pos="0 0 0" mass="1.40185" diaginertia="0.127849 0.127849 0.252333"/>
            <joint name="joint4" range="-6.28319 6.28319" actuatorfrcrange="-28 28" armature="0.1" damping="1" frictionloss="0.5" axis="0 1 0"/>
            <body name="wrist_2_link" pos="0 0.093 0">
              <inertial pos="0 0 0" mass="1.40185" diaginertia="0.127849 0.127849 0.252333"/>
              <joint name="joint5" range="-6.28319 6.28319" actuatorfrcrange="-28 28" armature="0.1" damping="1" frictionloss="0.5"/>
              <body name="wrist_3_link" pos="0 0 0.09465">
                <inertial pos="0 0 0" mass="0.216085" diaginertia="0.0197069 0.0197069 0.0388953"/>
                <joint name="joint6" range="-6.28319 6.28319" actuatorfrcrange="-28 28" armature="0.1" damping="1" frictionloss="0.5" axis="0 1 0"/>
                <frame pos="0 0.0823 0" quat="0.707107 0 0 0.707107"/>
                <frame pos="0 0.0823 0" quat="0.707107 -0.707107 0 0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <frame quat="0 0 0 -1"/>
  </worldbody>
</mujoco>
