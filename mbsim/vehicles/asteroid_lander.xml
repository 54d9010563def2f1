<!-- A lander with four sprung legs over the surface of a small body (the
     asteroid_landing scenario). The surface is a static sphere of radius
     500 m about the world origin (a 1 km asteroid; the scenario puts its
     point-mass gravity there). Each leg hangs from a hinge at a corner of the
     hub's base, its axis horizontal and tangent to the hub, so that a leg
     folds outwards under load against the hinge's spring and damper (the
     shock absorber); its foot is a sphere. -->
<mujoco model="asteroid_lander">
  <compiler angle="degree"/>
  <default>
    <joint type="hinge" stiffness="20" damping="200"/>
    <geom contype="1" conaffinity="1"/>
  </default>
  <worldbody>
    <geom name="surface" type="sphere" size="500"/>
    <body name="lander" pos="0 0 501.5">
      <freejoint name="lander_free"/>
      <geom name="hub" type="box" size="0.6 0.6 0.4" mass="400"/>
      <body name="leg_1" pos="0.6 0.6 -0.4">
        <joint name="leg_1_hinge" axis="-1 1 0"/>
        <geom name="strut_1" type="capsule" fromto="0 0 0 0.3 0.3 -0.6" size="0.04" mass="8"/>
        <geom name="foot_1" type="sphere" pos="0.3 0.3 -0.6" size="0.1" mass="2"/>
      </body>
      <body name="leg_2" pos="-0.6 0.6 -0.4">
        <joint name="leg_2_hinge" axis="-1 -1 0"/>
        <geom name="strut_2" type="capsule" fromto="0 0 0 -0.3 0.3 -0.6" size="0.04" mass="8"/>
        <geom name="foot_2" type="sphere" pos="-0.3 0.3 -0.6" size="0.1" mass="2"/>
      </body>
      <body name="leg_3" pos="-0.6 -0.6 -0.4">
        <joint name="leg_3_hinge" axis="1 -1 0"/>
        <geom name="strut_3" type="capsule" fromto="0 0 0 -0.3 -0.3 -0.6" size="0.04" mass="8"/>
        <geom name="foot_3" type="sphere" pos="-0.3 -0.3 -0.6" size="0.1" mass="2"/>
      </body>
      <body name="leg_4" pos="0.6 -0.6 -0.4">
        <joint name="leg_4_hinge" axis="1 1 0"/>
        <geom name="strut_4" type="capsule" fromto="0 0 0 0.3 -0.3 -0.6" size="0.04" mass="8"/>
        <geom name="foot_4" type="sphere" pos="0.3 -0.3 -0.6" size="0.1" mass="2"/>
      </body>
    </body>
  </worldbody>
</mujoco>
