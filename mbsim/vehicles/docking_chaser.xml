<!-- The chaser of mbsim's docking scenario: a 500 kg bus with a docking port
     on its +x face (the port's frame: x out of the face). Thrust and torque are
     applied at the bus centre of mass by the scenario (body thrusters). -->
<mujoco model="docking_chaser">
  <worldbody>
    <body name="bus" pos="-10.6 0.3 0.1" euler="0 0 3">
      <freejoint name="bus"/>
      <geom type="box" size="0.6 0.5 0.5" mass="500" rgba="0.8 0.8 0.85 1"/>
      <geom type="cylinder" pos="0.65 0 0" euler="0 90 0" size="0.12 0.05" mass="5"
            rgba="0.9 0.6 0.2 1"/>
      <site name="port" pos="0.7 0 0"/>
    </body>
  </worldbody>
</mujoco>
