<mujoco model="follower">
  <!-- The 2019 follower car (Dunn 2019, Section III): a Perseids 4WD chassis, four TT gear motors
       on fixed axles driven by an L293D from a 9 V battery, a Raspberry Pi Zero W, a 5 V power
       bank and a front camera. Slip-steered: no steering joint, only the left and right duties.
       Where every number comes from, and how faithful it is: README.md next to this file. -->
  <compiler angle="degree" autolimits="true"/>

  <default>
    <default class="follower">
      <!-- Visual parts carry their mass explicitly; the onboard camera does not draw group 2. -->
      <geom contype="0" conaffinity="0" group="2" density="0"/>
      <default class="wheel">
        <!-- Gearbox-side inertia: the TT motor's rotor (about 6e-8 kg m^2) times 48^2. -->
        <joint type="hinge" axis="0 1 0" armature="1.38e-4"/>
        <!-- Tyre compliance: 1000 N/m radial, preloaded by the car's weight, keeps all four loaded. -->
        <default class="tyre_spring">
          <joint type="slide" axis="0 0 1" stiffness="1000" damping="12" springref="-0.0015"
                 range="-0.006 0.006" armature="0"/>
        </default>
        <!-- priority: the tyre's coefficient is the contact's, whatever the floor's (MuJoCo takes the
             larger of two equal-priority geoms'). -->
        <default class="tyre_contact">
          <geom type="sphere" size="0.0325" mass="0.025" group="3" contype="1" conaffinity="1" priority="1"
                condim="3" friction="0.841 0.005 0.0001" solref="0.01 1" solimp="0.9 0.95 0.001"/>
        </default>
        <default class="tyre_visual">
          <geom type="cylinder" size="0.0325 0.013" euler="90 0 0" rgba="0.08 0.08 0.08 1"/>
        </default>
      </default>
      <default class="tt_motor">
        <!-- TT gear motor referred to the wheel: motor constant (the left side's; the right side's
             motors have their own class), terminal resistance, LuGre gearbox friction (bristles, their
             damping, Coulomb, static, Stribeck). The input is the terminal voltage twin.drive computes
             from the duty, the battery and the L293D; the driver's clamp diodes hold it within 1.3 V
             beyond the rails. -->
        <dcmotor motorconst="0.3230 0.3230" resistance="14.5" lugre="10 0.155 0.003725 0.07089 2.5" ctrlrange="-1.3 10.3"/>
        <default class="tt_motor_right">
          <dcmotor motorconst="0.3653 0.3653"/>
        </default>
      </default>
    </default>
  </default>

  <custom>
    <!-- Section III: a 9 V alkaline battery feeds the L293D, which loses about 3 V (9 V in, 6 V out);
         the battery's internal resistance is shared by the four motors (twin.drive). -->
    <numeric name="battery_emf_v" data="9.0"/>
    <numeric name="battery_resistance_ohm" data="1.7"/>
    <numeric name="bridge_drop_v" data="3.0"/>
    <!-- 1: the PWM drives the L293D's enables (fast decay, the motors coast between pulses);
         0: its inputs (slow decay, shorted between pulses: the report's time-average voltage). -->
    <numeric name="pwm_on_enable" data="0"/>
  </custom>

  <worldbody>
    <body name="chassis" pos="0 0 0.0325" childclass="follower">
      <freejoint name="root"/>
      <site name="imu" pos="0 0 0.02"/>
      <geom name="deck_lower" type="box" size="0.125 0.056 0.0015" pos="0 0 0.012" mass="0.06" rgba="0.9 0.75 0.2 1"/>
      <geom name="deck_upper" type="box" size="0.11 0.056 0.0015" pos="0 0 0.045" mass="0.05" rgba="0.9 0.75 0.2 1"/>
      <geom name="powerbank" type="box" size="0.05 0.035 0.011" pos="-0.02 0 0.058" mass="0.20" rgba="0.15 0.15 0.17 1"/>
      <geom name="battery_9v" type="box" size="0.024 0.013 0.008" pos="-0.06 0 0.028" mass="0.045" rgba="0.2 0.4 0.8 1"/>
      <geom name="motor_fl" type="box" size="0.025 0.011 0.0095" pos="0.03 0.044 0" mass="0.029" rgba="0.95 0.8 0.1 1"/>
      <geom name="motor_fr" type="box" size="0.025 0.011 0.0095" pos="0.03 -0.044 0" mass="0.029" rgba="0.95 0.8 0.1 1"/>
      <geom name="motor_rl" type="box" size="0.025 0.011 0.0095" pos="-0.03 0.044 0" mass="0.029" rgba="0.95 0.8 0.1 1"/>
      <geom name="motor_rr" type="box" size="0.025 0.011 0.0095" pos="-0.03 -0.044 0" mass="0.029" rgba="0.95 0.8 0.1 1"/>
      <geom name="electronics" type="box" size="0.04 0.03 0.008" pos="0.06 0 0.026" mass="0.019" rgba="0.1 0.45 0.2 1"/>
      <geom name="camera_mount" type="box" size="0.005 0.0125 0.0125" pos="0.115 0 0.0675" mass="0.01" rgba="0.1 0.3 0.1 1"/>
      <!-- Collides with walls and furniture only (the wheels carry the car). -->
      <geom name="bumper" type="box" size="0.125 0.085 0.03" pos="0 0 0.03" contype="2" conaffinity="2" group="4"/>
      <!-- 80x60 px, 4:3, f = 86.13 px, principal point 8.14 px right of centre: the image spans
           -29.2 to +20.3 deg of azimuth (Eq. 13). Image x to the car's right, y up; looks along +x,
           0.10 m above the floor (plus the tyres' 1.5 mm preload). -->
      <camera name="onboard" pos="0.121 0 0.0675" xyaxes="0 -1 0 0 0 1"
              resolution="80 60" sensorsize="0.0036 0.0027" focalpixel="86.13 86.13" principalpixel="-8.14 0"/>
      <!-- The front axle's toe (euler z of both front wheels, degrees, positive: pointing left), which
           makes the car curve at equal duties: theta_0 = 15 deg (Eq. 21) corrects it. -->
      <body name="wheel_fl" pos="0.05 0.072 0" euler="0 0 0.711" childclass="wheel">
        <joint name="tyre_fl" class="tyre_spring"/>
        <joint name="wheel_fl"/>
        <geom name="wheel_fl" class="tyre_contact"/>
        <geom name="wheel_fl_visual" class="tyre_visual"/>
      </body>
      <body name="wheel_fr" pos="0.05 -0.072 0" euler="0 0 0.711" childclass="wheel">
        <joint name="tyre_fr" class="tyre_spring"/>
        <joint name="wheel_fr"/>
        <geom name="wheel_fr" class="tyre_contact"/>
        <geom name="wheel_fr_visual" class="tyre_visual"/>
      </body>
      <body name="wheel_rl" pos="-0.05 0.072 0" childclass="wheel">
        <joint name="tyre_rl" class="tyre_spring"/>
        <joint name="wheel_rl"/>
        <geom name="wheel_rl" class="tyre_contact"/>
        <geom name="wheel_rl_visual" class="tyre_visual"/>
      </body>
      <body name="wheel_rr" pos="-0.05 -0.072 0" childclass="wheel">
        <joint name="tyre_rr" class="tyre_spring"/>
        <joint name="wheel_rr"/>
        <geom name="wheel_rr" class="tyre_contact"/>
        <geom name="wheel_rr_visual" class="tyre_visual"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Each L293D channel drives the two motors of one side in parallel; the sides' motors differ. -->
    <dcmotor name="motor_fl" joint="wheel_fl" class="tt_motor"/>
    <dcmotor name="motor_rl" joint="wheel_rl" class="tt_motor"/>
    <dcmotor name="motor_fr" joint="wheel_fr" class="tt_motor_right"/>
    <dcmotor name="motor_rr" joint="wheel_rr" class="tt_motor_right"/>
  </actuator>

  <sensor>
    <velocimeter name="chassis_velocity" site="imu"/>
    <gyro name="chassis_gyro" site="imu"/>
  </sensor>
</mujoco>
