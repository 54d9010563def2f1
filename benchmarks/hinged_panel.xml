<!-- A hub with one hinged panel on a torsional spring and damper: the vehicle of the
     cross-validation against Basilisk's HingedRigidBodyStateEffector
     (benchmarks/bsm_validation.py, docs/bsm_validation.md). The numbers are those of
     Basilisk's own test of that effector: hub 750 kg, diag(900, 800, 600) kg m^2 about
     its centre of mass at (0, 0, 1) m; panel 100 kg, diag(100, 50, 50) kg m^2 in its
     frame, centre of mass 1.5 m from the hinge, hinge at (0.5, 0, 1) m with the hinge
     frame rotated 180 deg about the hub's z axis; spring 100 N m/rad, damper
     5 N m s/rad, rest angle 0. -->
<mujoco>
  <option>
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="hub" pos="0 0 0">
      <freejoint name="hubFree"/>
      <inertial pos="0 0 1" mass="750.0" diaginertia="900.0 800.0 600.0"/>
      <geom type="box" pos="0 0 1" size="0.5 0.5 0.5" rgba="0.6 0.6 0.6 1"/>
      <body name="panel" pos="0.5 0 1" quat="0 0 0 1">
        <joint name="panelHinge" type="hinge" axis="0 1 0" stiffness="100" damping="5"
               limited="false"/>
        <inertial pos="-1.5 0 0" mass="100.0" diaginertia="100.0 50.0 50.0"/>
        <geom type="box" pos="-1.5 0 0" size="1.5 0.6 0.02" rgba="0.2 0.3 0.8 1"/>
      </body>
    </body>
  </worldbody>
</mujoco>
