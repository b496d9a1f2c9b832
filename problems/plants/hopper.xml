<mujoco model="slipopt_hopper">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.0001" gravity="0 0 -9.81" integrator="RK4">
    <flag energy="enable"/>
  </option>
  <default>
    <geom contype="1" conaffinity="1" condim="1" solref="0.0004 1.0" solimp="0.9999 0.9999 0.001 0.5 2.0"/>
  </default>
  <worldbody>
    <geom name="ground0" type="box" pos="0.0 0 -1.0025" size="1000.0 1 0.9975" contype="1" conaffinity="3" rgba="0.6 0.6 0.55 1"/>
    <body name="body" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0" limited="false"/>
      <joint name="z" type="slide" axis="0 0 1" limited="false"/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="1e-09 1e-09 1e-09"/>
      <!-- the body touches the ground only where the SLIP's point body would: a small sphere -->
      <geom name="torso" type="sphere" size="0.005" contype="2" conaffinity="0" rgba="0.2 0.4 0.8 1"/>
      <body name="thigh">
        <joint name="hip" type="hinge" axis="0 -1 0" limited="false"/>
        <inertial pos="0 0 0" mass="1e-09" diaginertia="1e-09 1e-09 1e-09"/>
        <body name="shank">
          <joint name="leg" type="slide" axis="0 0 -1" range="0.05 1.5" limited="true"
                 stiffness="0" springref="1.0"
                 solreflimit="0.0004 1.0" solimplimit="0.9999 0.9999 0.001 0.5 2.0"/>
          <inertial pos="0 0 0" mass="1e-09" diaginertia="1e-09 1e-09 1e-09"/>
          <body name="foot">
            <joint name="ankle" type="hinge" axis="0 -1 0" limited="false"/>
            <inertial pos="0 0 0" mass="0.01" diaginertia="1e-09 1e-09 1e-09"/>
            <!-- frictionless: the pin holds the toe in stance, and a normal force through the
                 foot's centre puts no torque on the leg -->
            <geom name="foot" type="sphere" size="0.005" condim="1" rgba="0.8 0.3 0.2 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <!-- the toe pinned where it lands, from touchdown to liftoff (the SLIP's toe does not slip;
         MuJoCo's soft friction creeps by about a millimetre over a stance) -->
    <connect name="toe" body1="foot" body2="world" anchor="0 0 0" active="false"
             solref="0.0004 1.0" solimp="0.9999 0.9999 0.001 0.5 2.0"/>
  </equality>
  <actuator>
    <position name="hip_servo" joint="hip" kp="0" kv="0"/>
    <position name="leg_servo" joint="leg" kp="0" kv="0"/>
  </actuator>
</mujoco>
