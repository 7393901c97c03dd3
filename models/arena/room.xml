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
    <headlight ambient="0.35 0.35 0.35" diffuse="0.25 0.25 0.25" specular="0 0 0"/>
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
    <!-- Textures are MuJoCo builtins (no files): the real room's frames show dark floorboards, pale
         walls with white skirting, pictures, cushions and wooden furniture, and the odometry needs
         their edges (a blank wall gives it nothing to lock onto). -->
    <texture name="laminate" type="2d" builtin="checker" width="64" height="512"
             rgb1="0.46 0.33 0.24" rgb2="0.38 0.27 0.19" mark="random" random="0.03" markrgb="0.26 0.18 0.13"/>
    <material name="laminate" texture="laminate" texrepeat="24 2" specular="0.3" shininess="0.7"/>
    <!-- Painted walls, flat: a plaster texture cost 0.04 ms a frame and added no edge at 80x60. -->
    <material name="wall" rgba="0.90 0.88 0.84 1" specular="0"/>
    <texture name="fabric" type="2d" builtin="checker" width="32" height="32"
             rgb1="0.78 0.78 0.80" rgb2="0.72 0.72 0.75" mark="random" random="0.05" markrgb="0.58 0.58 0.62"/>
    <material name="fabric" texture="fabric" texrepeat="8 8" specular="0"/>
    <texture name="wood" type="2d" builtin="checker" width="16" height="256"
             rgb1="0.42 0.29 0.18" rgb2="0.34 0.23 0.14" mark="random" random="0.06" markrgb="0.22 0.14 0.08"/>
    <material name="wood" texture="wood" texrepeat="4 1" specular="0.1"/>
    <material name="skirting" rgba="0.90 0.89 0.86 1" specular="0"/>
    <texture name="picture" type="2d" builtin="gradient" width="64" height="64" rgb1="0.75 0.62 0.45" rgb2="0.20 0.28 0.35"
             mark="random" random="0.08" markrgb="0.95 0.92 0.85"/>
    <material name="picture" texture="picture" specular="0.2"/>
    <material name="frame" rgba="0.10 0.08 0.07 1" specular="0.2"/>
    <material name="cushion" rgba="0.45 0.50 0.58 1" specular="0"/>
    <material name="sheet" rgba="0.03 0.03 0.03 1" specular="0"/>
    <!-- The window: emissive white, clipped to 255 by the camera whatever the exposure. -->
    <material name="window" rgba="1 1 1 1" emission="1" specular="0"/>
    <material name="confuser" rgba="0.70 0.62 0.12 1" specular="0"/>
  </asset>

  <worldbody>
    <!-- The room's broad ceiling light: straight down, the same direction everywhere, so the ball is
         shaded alike wherever the cars are. The window's daylight reaches the room through its sheer
         curtains and off the walls, as fill light (ambient), not as a beam. Numbers: README.md. -->
    <light name="ceiling" type="directional" pos="0 0 2.4" dir="0 0 -1" castshadow="false"
           diffuse="0.30 0.30 0.28" specular="0.1 0.1 0.1"/>
    <light name="daylight" type="directional" pos="3 0 2" dir="-1 0 -0.4" castshadow="false"
           diffuse="0 0 0" ambient="0.10 0.10 0.11" specular="0 0 0"/>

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
      <geom name="side_table" size="0.2 0.2 0.3" pos="2.6 1.75 0.3" material="wood"/>
    </body>

    <!-- What the camera sees but nothing touches: skirting, pictures, cushions, a lamp, a door. -->
    <body name="decor" childclass="decor">
      <geom name="skirting_east" type="box" size="0.012 2.5 0.04" pos="2.988 0 0.04" material="skirting"/>
      <geom name="skirting_west" type="box" size="0.012 2.5 0.04" pos="-2.988 0 0.04" material="skirting"/>
      <geom name="skirting_north" type="box" size="3 0.012 0.04" pos="0 2.488 0.04" material="skirting"/>
      <geom name="skirting_south" type="box" size="3 0.012 0.04" pos="0 -2.488 0.04" material="skirting"/>
      <geom name="cushion_1" type="box" size="0.1 0.2 0.18" pos="2.66 0.0 0.58" euler="0 -15 0" material="cushion"/>
      <geom name="cushion_2" type="box" size="0.1 0.2 0.18" pos="2.66 0.85 0.58" euler="0 -15 0" material="fabric"/>
      <geom name="lamp_base" type="box" size="0.03 0.03 0.2" pos="2.6 1.75 0.8" material="frame"/>
      <geom name="lamp_shade" type="box" size="0.14 0.14 0.12" pos="2.6 1.75 1.1" material="skirting"/>
      <geom name="picture_north_frame" type="box" size="0.36 0.01 0.27" pos="-0.8 2.49 1.45" material="frame"/>
      <geom name="picture_north" type="box" size="0.32 0.012 0.23" pos="-0.8 2.488 1.45" material="picture"/>
      <geom name="picture_south_frame" type="box" size="0.5 0.01 0.32" pos="0.6 -2.49 1.4" material="frame"/>
      <geom name="picture_south" type="box" size="0.46 0.012 0.28" pos="0.6 -2.488 1.4" material="picture"/>
      <geom name="picture_west_frame" type="box" size="0.01 0.3 0.4" pos="-2.99 0.6 1.35" material="frame"/>
      <geom name="picture_west" type="box" size="0.012 0.26 0.36" pos="-2.988 0.6 1.35" material="picture"/>
      <geom name="door" type="box" size="0.45 0.012 1.0" pos="2.0 2.488 1.0" material="wood"/>
    </body>

    <!-- Optional confusers (twin.sim.world removes them unless asked): yellowish, not the ball. -->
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
