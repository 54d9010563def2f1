<!-- The target of mbsim's docking scenario: a 2000 kg station module with a
     docking port on its -x face (the port's frame: x into the face, so that it
     coincides with the chaser's port when docked). -->
<mujoco model="docking_target">
  <worldbody>
    <body name="bus" pos="1.0 0 0">
      <freejoint name="bus"/>
      <geom type="box" size="1.0 0.9 0.9" mass="2000" rgba="0.7 0.75 0.8 1"/>
      <geom type="cylinder" pos="-1.05 0 0" euler="0 90 0" size="0.2 0.05" mass="5"
            rgba="0.3 0.5 0.8 1"/>
      <site name="port" pos="-1.1 0 0"/>
    </body>
  </worldbody>
</mujoco>
