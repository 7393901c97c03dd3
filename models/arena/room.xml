<mujoco model="room">
  <!-- The living room of the 2019 tests (Section III, V, VI): laminate floor, walls, a sofa,
       a table and chairs, a window far brighter than the room, a black sheet that the scenario
       raises between the cars, and optional yellowish confusers. Also the world's physics and
       rendering options. Numbers: README.md next to this file. -->
  <compiler angle="degree" autolimits="true"/>
  <!-- 2 ms step (3 ms moves the spins by 0.2-0.3 %: README.md); elliptic cones keep the slip-steered yaw clean; implicitfast
       integrates the motors' back-EMF damping implicitly. -->
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" solver="CG"/>

  <visual>
    <!-- No shadows, no multisampling: an 80x60 frame in about 1 ms instead of 32 ms. One quad per
         box face and coarse spheres: Mesa's software rasteriser draws the frame in 0.4 ms, not 0.7. -->
    <quality shadowsize="0" offsamples="0" numquads="1" numslices="12" numstacks="8"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.08 0.08 0.08" specular="0 0 0"/>
    <map znear="0.01" zfar="20"/>
    <global offwidth="640" offheight="480"/>
  </visual>

  <default>
    <default class="room">
      <!-- Contact bits: 1 = floor and the follower's tyres, 2 = walls, furniture and its bumper. -->
      <geom contype="2" conaffinity="2" condim="3" friction="0.35 0.005 0.0001"/>
      <default class="furniture">
        <geom type="box" material="fabric"/>
      </default>
      <default class="decor">
        <geom contype="0" conaffinity="0" density="0"/>
      </default>
    </default>
  </default>

  <asset>
    <texture name="laminate" type="2d" builtin="checker" width="64" height="512"
             rgb1="0.40 0.30 0.22" rgb2="0.35 0.26 0.19" mark="random" random="0.02" markrgb="0.25 0.18 0.13"/>
    <material name="laminate" texture="laminate" texrepeat="12 2" specular="0.25" shininess="0.6"/>
    <material name="wall" rgba="0.78 0.76 0.72 1" specular="0"/>
    <material name="fabric" rgba="0.62 0.62 0.64 1" specular="0"/>
    <material name="wood" rgba="0.40 0.28 0.18 1" specular="0.1"/>
    <material name="sheet" rgba="0.03 0.03 0.03 1" specular="0"/>
    <!-- The window: emissive white, clipped to 255 by the camera whatever the exposure. -->
    <material name="window" rgba="1 1 1 1" emission="1" specular="0"/>
    <material name="confuser" rgba="0.70 0.62 0.12 1" specular="0"/>
  </asset>

  <worldbody>
    <light name="ceiling" pos="0 0 2.4" dir="0 0 -1" directional="false" castshadow="false"
           diffuse="0.30 0.30 0.28" specular="0.1 0.1 0.1" attenuation="1 0 0"/>
    <light name="daylight" pos="3 0 2" dir="-1 0 -0.4" directional="true" castshadow="false"
           diffuse="0.30 0.30 0.32" specular="0.15 0.15 0.15"/>

    <geom name="floor" class="room" type="plane" size="3 2.5 0.5" material="laminate" contype="1" conaffinity="1"/>
    <geom name="wall_east" class="room" type="box" size="0.05 2.5 1.25" pos="3.05 0 1.25" material="wall"/>
    <geom name="wall_west" class="room" type="box" size="0.05 2.5 1.25" pos="-3.05 0 1.25" material="wall"/>
    <geom name="wall_north" class="room" type="box" size="3 0.05 1.25" pos="0 2.55 1.25" material="wall"/>
    <geom name="wall_south" class="room" type="box" size="3 0.05 1.25" pos="0 -2.55 1.25" material="wall"/>
    <!-- 1.6 m x 1.4 m window in the east wall, sill 0.35 m above the floor. -->
    <geom name="window" class="decor" type="box" size="0.01 0.8 0.7" pos="2.995 0.6 1.05" material="window"/>

    <body name="furniture" childclass="furniture">
      <geom name="sofa_seat" size="0.45 1.0 0.22" pos="2.45 0.4 0.22"/>
      <geom name="sofa_back" size="0.12 1.0 0.25" pos="2.83 0.4 0.6"/>
      <geom name="armchair" size="0.45 0.45 0.25" pos="1.6 -2.0 0.25"/>
      <geom name="table" size="0.5 0.35 0.02" pos="-2.2 1.6 0.73" material="wood"/>
      <geom name="table_leg1" size="0.02 0.02 0.36" pos="-2.65 1.3 0.36" material="wood"/>
      <geom name="table_leg2" size="0.02 0.02 0.36" pos="-1.75 1.3 0.36" material="wood"/>
      <geom name="table_leg3" size="0.02 0.02 0.36" pos="-2.65 1.9 0.36" material="wood"/>
      <geom name="table_leg4" size="0.02 0.02 0.36" pos="-1.75 1.9 0.36" material="wood"/>
      <geom name="shelf" size="0.18 0.6 0.9" pos="-2.8 -1.2 0.9" material="wood"/>
    </body>

    <!-- Optional confusers (twin.world removes them unless asked): yellowish, not the ball. -->
    <body name="confusers" childclass="decor">
      <geom name="cushion" type="box" size="0.18 0.18 0.06" pos="2.35 -0.2 0.5" euler="0 0 20" material="confuser"/>
      <geom name="toy_box" type="box" size="0.08 0.12 0.05" pos="-1.2 -2.2 0.05" material="confuser"/>
    </body>

    <!-- A black A4 sheet held up between the cars (Section V, sporadic missed detections).
         Parked below the floor until the scenario raises it. -->
    <body name="sheet" mocap="true" pos="0 0 -1">
      <geom name="sheet" class="decor" type="box" size="0.001 0.105 0.15" material="sheet"/>
    </body>
  </worldbody>
</mujoco>
