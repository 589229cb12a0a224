<!-- A 3-DOF arm with a two-finger gripper, written as MuJoCo models are published: joint damping,
     friction loss and armature from <default>, masses from the geoms, motors with control ranges, and
     fingers coupled by an equality constraint and driven through a tendon, a position
     servo with a force range on the first joint, a keyframe. The framework's controllers
     drive independent joints, so the coupled fingers are locked (at 0 unless told otherwise); see
     docs/robots.md for the command. -->
<mujoco model="mjcf_arm">
  <compiler angle="radian"/>
  <option timestep="0.002" gravity="0 0 -9.81"/>
  <default>
    <joint damping="0.5" frictionloss="0.2" armature="0.05"/>
    <geom contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1"/>
  </default>
  <worldbody>
    <body name="base">
      <geom type="cylinder" size="0.06 0.05" mass="2"/>
      <body name="upper" pos="0 0 0.1">
        <joint name="shoulder_yaw" type="hinge" axis="0 0 1" range="-2.9 2.9"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.04" mass="3"/>
        <body name="middle" pos="0 0 0.3">
          <joint name="shoulder_pitch" type="hinge" axis="0 1 0" range="-2 2" damping="1.0"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.035" mass="2"/>
          <body name="forearm" pos="0.3 0 0">
            <joint name="elbow" type="hinge" axis="0 1 0" range="-2.4 2.4" frictionloss="0.1"/>
            <inertial pos="0.12 0 0" mass="1" diaginertia="0.002 0.01 0.01"/>
            <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.03"/>
            <body name="hand" pos="0.25 0 0">
              <geom type="box" size="0.02 0.04 0.02" mass="0.3"/>
              <body name="left_finger" pos="0.03 0 0">
                <joint name="finger_left" type="slide" axis="0 1 0" range="0 0.04"/>
                <geom type="box" pos="0.02 0.01 0" size="0.02 0.005 0.01" mass="0.05"/>
              </body>
              <body name="right_finger" pos="0.03 0 0">
                <joint name="finger_right" type="slide" axis="0 -1 0" range="0 0.04"/>
                <geom type="box" pos="0.02 -0.01 0" size="0.02 0.005 0.01" mass="0.05"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="grip">
      <joint joint="finger_left" coef="0.5"/>
      <joint joint="finger_right" coef="0.5"/>
    </fixed>
  </tendon>
  <equality>
    <joint joint1="finger_left" joint2="finger_right" polycoef="0 1 0 0 0"/>
  </equality>
  <actuator>
    <general name="shoulder_yaw" joint="shoulder_yaw" biastype="affine" gainprm="400" biasprm="0 -400 -40"
             ctrlrange="-2.9 2.9" forcerange="-40 40"/>
    <motor name="shoulder_pitch" joint="shoulder_pitch" ctrlrange="-40 40"/>
    <motor name="elbow" joint="elbow" ctrlrange="-20 20"/>
    <position name="gripper" tendon="grip" kp="100" ctrlrange="0 0.04" forcerange="-20 20"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 0.6 -1.2 0.02 0.02" ctrl="0 0 0 0.02"/>
  </keyframe>
</mujoco>
