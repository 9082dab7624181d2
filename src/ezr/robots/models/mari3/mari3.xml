<mujoco model="mari3">
  <!-- A MARI-3-class biped (13 DOF, ~1.2 m, 40 kg). Figures: see README.md. -->
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast" cone="elliptic"/>

  <default>
    <default class="mari3">
      <joint type="hinge" damping="2.0" armature="0.05" frictionloss="0.0"/>
      <position inheritrange="1"/>
      <site group="4" rgba="1 0.3 0.3 1"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" rgba="0.75 0.75 0.8 1"/>
      </default>
      <default class="foot">
        <geom type="box" group="3" contype="1" conaffinity="0" density="0" friction="1.0 0.02 0.001"
              condim="3" rgba="0.2 0.2 0.25 1"/>
      </default>
      <default class="hip_yaw">
        <joint axis="0 0 1" range="-0.6 0.6"/>
        <position kp="6000" forcerange="-60 60"/>
      </default>
      <default class="hip_roll">
        <joint axis="1 0 0" range="-0.5 0.5"/>
        <position kp="30000" forcerange="-120 120"/>
      </default>
      <default class="hip_pitch">
        <joint axis="0 1 0" range="-1.8 0.8" damping="10"/>
        <position kp="30000" forcerange="-150 150"/>
      </default>
      <default class="knee">
        <joint axis="0 1 0" range="-0.05 2.4" damping="10"/>
        <position kp="60000" forcerange="-150 150"/>
      </default>
      <default class="ankle_pitch">
        <joint axis="0 1 0" range="-1.0 1.0" damping="10"/>
        <position kp="30000" forcerange="-100 100"/>
      </default>
      <default class="ankle_roll">
        <joint axis="1 0 0" range="-0.5 0.5"/>
        <position kp="30000" forcerange="-80 80"/>
      </default>
      <default class="waist_yaw">
        <joint axis="0 0 1" range="-1.0 1.0"/>
        <position kp="6000" forcerange="-60 60"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="pelvis" pos="0 0 0.525" childclass="mari3">
      <inertial pos="0 0 0.03" mass="6.0" diaginertia="0.041 0.020 0.047"/>
      <freejoint name="root"/>
      <geom class="visual" type="box" size="0.08 0.13 0.06" pos="0 0 0.03"/>

      <body name="right_hip_yaw_link" pos="0 -0.08 0">
        <inertial pos="0 0 0.02" mass="1.0" diaginertia="0.0012 0.0012 0.0010"/>
        <joint name="right_hip_yaw" class="hip_yaw"/>
        <geom class="visual" type="cylinder" size="0.035 0.025" pos="0 0 0.025"/>
        <body name="right_hip_roll_link">
          <inertial pos="0 0 0" mass="1.0" diaginertia="0.0010 0.0012 0.0012"/>
          <joint name="right_hip_roll" class="hip_roll"/>
          <geom class="visual" type="cylinder" size="0.035 0.03" euler="0 1.5707963267948966 0"/>
          <body name="right_thigh">
            <inertial pos="0 0 -0.11" mass="3.5" diaginertia="0.022 0.022 0.0044"/>
            <joint name="right_hip_pitch" class="hip_pitch"/>
            <geom class="visual" type="capsule" size="0.045" fromto="0 0 0 0 0 -0.26"/>
            <body name="right_shank" pos="0 0 -0.26">
              <inertial pos="0 0 -0.11" mass="2.5" diaginertia="0.016 0.016 0.0033"/>
              <joint name="right_knee" class="knee"/>
              <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 -0.26"/>
              <body name="right_ankle_link" pos="0 0 -0.26">
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.0002 0.0002 0.0002"/>
                <joint name="right_ankle_pitch" class="ankle_pitch"/>
                <geom class="visual" type="cylinder" size="0.03 0.03" euler="1.5707963267948966 0 0"/>
                <body name="right_foot">
                  <inertial pos="0.01 0 -0.05" mass="1.5" diaginertia="0.0021 0.0064 0.0079"/>
                  <joint name="right_ankle_roll" class="ankle_roll"/>
                  <geom name="right_foot_visual" class="visual" type="box" size="0.11 0.06 0.015" pos="0 0 -0.055"/>
                  <geom name="right_foot_collision" class="foot" size="0.11 0.06 0.015" pos="0 0 -0.055"/>
                  <site name="right_sole" pos="0 0 -0.07" size="0.01"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="left_hip_yaw_link" pos="0 0.08 0">
        <inertial pos="0 0 0.02" mass="1.0" diaginertia="0.0012 0.0012 0.0010"/>
        <joint name="left_hip_yaw" class="hip_yaw"/>
        <geom class="visual" type="cylinder" size="0.035 0.025" pos="0 0 0.025"/>
        <body name="left_hip_roll_link">
          <inertial pos="0 0 0" mass="1.0" diaginertia="0.0010 0.0012 0.0012"/>
          <joint name="left_hip_roll" class="hip_roll"/>
          <geom class="visual" type="cylinder" size="0.035 0.03" euler="0 1.5707963267948966 0"/>
          <body name="left_thigh">
            <inertial pos="0 0 -0.11" mass="3.5" diaginertia="0.022 0.022 0.0044"/>
            <joint name="left_hip_pitch" class="hip_pitch"/>
            <geom class="visual" type="capsule" size="0.045" fromto="0 0 0 0 0 -0.26"/>
            <body name="left_shank" pos="0 0 -0.26">
              <inertial pos="0 0 -0.11" mass="2.5" diaginertia="0.016 0.016 0.0033"/>
              <joint name="left_knee" class="knee"/>
              <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 -0.26"/>
              <body name="left_ankle_link" pos="0 0 -0.26">
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.0002 0.0002 0.0002"/>
                <joint name="left_ankle_pitch" class="ankle_pitch"/>
                <geom class="visual" type="cylinder" size="0.03 0.03" euler="1.5707963267948966 0 0"/>
                <body name="left_foot">
                  <inertial pos="0.01 0 -0.05" mass="1.5" diaginertia="0.0021 0.0064 0.0079"/>
                  <joint name="left_ankle_roll" class="ankle_roll"/>
                  <geom name="left_foot_visual" class="visual" type="box" size="0.11 0.06 0.015" pos="0 0 -0.055"/>
                  <geom name="left_foot_collision" class="foot" size="0.11 0.06 0.015" pos="0 0 -0.055"/>
                  <site name="left_sole" pos="0 0 -0.07" size="0.01"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="torso" pos="0 0 0.10">
        <inertial pos="0 0 0.25" mass="14.4" diaginertia="0.398 0.292 0.203"/>
        <joint name="waist_yaw" class="waist_yaw"/>
        <geom class="visual" type="box" size="0.10 0.15 0.18" pos="0 0 0.22"/>
        <geom class="visual" type="sphere" size="0.08" pos="0 0 0.46"/>
        <geom class="visual" type="capsule" size="0.035" fromto="0 0.19 0.40 0 0.19 0.10"/>
        <geom class="visual" type="capsule" size="0.035" fromto="0 -0.19 0.40 0 -0.19 0.10"/>
        <site name="torso" pos="0 0 0.25"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="right_hip_yaw" joint="right_hip_yaw" class="hip_yaw"/>
    <position name="right_hip_roll" joint="right_hip_roll" class="hip_roll"/>
    <position name="right_hip_pitch" joint="right_hip_pitch" class="hip_pitch"/>
    <position name="right_knee" joint="right_knee" class="knee"/>
    <position name="right_ankle_pitch" joint="right_ankle_pitch" class="ankle_pitch"/>
    <position name="right_ankle_roll" joint="right_ankle_roll" class="ankle_roll"/>
    <position name="left_hip_yaw" joint="left_hip_yaw" class="hip_yaw"/>
    <position name="left_hip_roll" joint="left_hip_roll" class="hip_roll"/>
    <position name="left_hip_pitch" joint="left_hip_pitch" class="hip_pitch"/>
    <position name="left_knee" joint="left_knee" class="knee"/>
    <position name="left_ankle_pitch" joint="left_ankle_pitch" class="ankle_pitch"/>
    <position name="left_ankle_roll" joint="left_ankle_roll" class="ankle_roll"/>
    <position name="waist_yaw" joint="waist_yaw" class="waist_yaw"/>
  </actuator>

  <sensor>
    <framequat name="torso_quat" objtype="site" objname="torso"/>
    <gyro name="torso_gyro" site="torso"/>
    <accelerometer name="torso_accel" site="torso"/>
  </sensor>

  <keyframe>
    <!-- Computed by ezr.robots.stand.compute_stand_qpos(): hip height 0.525 m, soles flat at
         x=0, y=±0.08, whole-body CoM over their midpoint. -->
    <key name="stand"
         qpos="-0.024278031334846698 0 0.524999999999999 1 0 0 0
               0 0 -0.5560911706954145 1.0055668254422296 -0.44947565474681517 0
               0 0 -0.5560911706954145 1.0055668254422296 -0.44947565474681517 0
               0"
         ctrl="0 0 -0.5560911706954145 1.0055668254422296 -0.44947565474681517 0
               0 0 -0.5560911706954145 1.0055668254422296 -0.44947565474681517 0
               0"/>
  </keyframe>
</mujoco>
