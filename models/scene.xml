<mujoco model="scene">
  <!-- A ready scene for people: python -m mujoco.viewer --mjcf models/scene.xml
       The room (with the world's options, lights and floor), the follower on its free joint and
       the truck on a mocap body, at the start of the `circle` scenario. Names match twin.sim.world's
       composition ("follower/...", "truck/..."); the twin composes the same three files itself. -->
  <include file="arena/room.xml"/>

  <asset>
    <model name="follower" file="follower/follower.xml"/>
    <model name="truck" file="leader/truck.xml"/>
  </asset>

  <worldbody>
    <frame pos="-0.591 -1.1 0">
      <attach model="follower" body="chassis" prefix="follower/"/>
    </frame>
    <body name="truck/" mocap="true" pos="0.3 -1.1 0">
      <attach model="truck" body="truck" prefix="truck/"/>
    </body>
  </worldbody>
</mujoco>
