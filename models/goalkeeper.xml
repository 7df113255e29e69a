<!--
  Camera-based robot goalkeeper: a ball rolls across a flat table towards a goal; a one-link
  keeper arm turning about a vertical axis inside the goal, driven by a voltage-controlled DC
  motor with an encoder, must block it; a fixed overhead camera sees the table.

  Source of the task: Adam, Busoniu, Babuska, "Experience replay for real-time reinforcement
  learning control", IEEE Trans. SMC Part C 42(2):201-212, 2012 (a goalkeeper robot that learns
  to block a ball seen by a video camera). The paper's geometry and numbers are not available
  here: every number below is a DESIGN CHOICE, chosen with the reason given, and read by the
  task from this file (rlbench/suite/goalkeeper.py), so changing it here changes the task.

  Units: SI throughout (m, kg, s, rad, N m, V). Frame: the table top is the plane z = 0; the
  goal line is x = 0, the field is x > 0 (balls come from the far side, x ~ 1.1 m, towards -x),
  y is across the table (+y to the left seen from the goal). Angles about +z, counter-clockwise
  seen from above.

  Table and goal (design choices: a table-football scale, large enough for 0.4-1.2 s shots):
  - field x in [0, 1.25] m, y in [-0.42, 0.42] m (numerics field_length, field_half_width);
    the ball leaving it (its centre past an edge) is "out".
  - goal mouth |y| < 0.15 m on the goal line x = 0 (numeric goal_half_width); the ball's centre
    crossing x = 0 inside the mouth is a "goal". Posts, net and lines are visual only.
  - table: the collision plane `table` (z = 0) under the ball; felt-like friction (sliding 0.5,
    torsional 0.005 m, rolling 2e-4 m, condim 6 on the ball; elliptic friction cones, which
    make MuJoCo's rolling resistance match the rigid-body value within 0.1 %, where pyramidal
    ones lose 1 % and let the contact creep). A solid ball rolling with rolling-friction
    coefficient mu_r decelerates at (5/7) mu_r g / r = 0.0701 m/s^2 (about 3 % of a 2 m/s
    shot's speed over the table; tests/test_goalkeeper.py checks it).

  Ball (design choice: a table-football-sized ball): `ball`, a free body, sphere radius
  r = 0.02 m, mass 0.025 kg, solid-sphere inertia (2/5) m r^2 = 4e-6 kg m^2 (explicit <inertial>).
  Orange with emission 0.4, so that it stays saturated under any shading and its colour occurs
  nowhere else in the overhead image (the perception segments it by colour). The headlight is
  dimmer than common/visual.xml's so that the overhead image does not saturate.

  Keeper (design choice: the arm's goal-line crossing y = d tan(theta) spans the whole mouth
  within the joint range): body `keeper`, hinge `keeper` about +z at the pivot (-d, 0, r),
  d = 0.10 m behind the goal line; theta = 0 points straight out of the goal (+x). The arm is a
  box 0.20 m long (0.016 m thick, 0.03 m high, centred at ball height) from the pivot; its
  crossing of the goal line reaches the posts at theta = atan(0.15 / 0.10) = 0.983 rad, where
  the arm (0.18 m to the line) still reaches 2 cm past it; joint range +-1.1 rad (soft limit
  stops). Only the ball collides: with the table plane and the arm (contype/conaffinity masks);
  everything else is visual.

  Motor (design choice: a small geared DC motor, values at the output shaft): voltage u in
  [-12, 12] V, torque = (K/R) u - (K^2/R) theta' with K = 0.08 N m/A (motor constant times
  gear ratio) and R = 10 ohm. In MJCF: actuator `motor` with gear K/R = 0.008 N m/V, and the
  back-EMF folded with the bearing friction b = 2e-4 N m s/rad into the joint damping
  b + K^2/R = 2e-4 + 0.08^2 / 10 = 8.4e-4 N m s/rad (no inductance: the viscous form is exact).
  Inertia about the axis: the arm (0.12 kg, a uniform bar: m l^2 / 12 = 4e-4 kg m^2 about its
  centre at 0.10 m, so 1.6e-3 about the pivot) plus the rotor's reflected inertia as armature
  6e-4 kg m^2: J = 2.2e-3 kg m^2. Stall torque 0.096 N m, stall acceleration 43.6 rad/s^2,
  mechanical time constant J / 8.4e-4 = 2.6 s. Reason: a bang-bang swing from the centre to a
  post (0.98 rad) takes 0.30 s, about what a 3 m/s shot leaves once the camera has its velocity,
  so the fastest shots to the corners test the keeper (a lighter arm blocks everything by
  merely sweeping). Encoder: 4096 counts/rev (numeric encoder_counts; the task quantises).

  Camera `overhead` (the sensing camera; design choice): 1.6 m above the table's middle, looking
  straight down, image x to world +x, image up to world +y; fovy 40 deg, so a 4:3 image spans
  1.55 x 1.16 m of the plane z = 0: the whole table. `overview` (side view, for videos) and
  `tracking` (follows the ball) are for people.

  Integrator: implicitfast, timestep 0.002 s = Ts / 10 (Ts = 0.02 s); a 3 m/s ball moves
  6 mm per physics step, less than the arm's 16 mm thickness, so contacts are never skipped.
  The solver's warm start is off, so that a step depends on the state and the voltage alone:
  N copies then step together through `mujoco.rollout` (rlbench.vector) exactly as each
  Environment steps. Against a warm-started solver the rolling ball's velocity differs by up
  to ~1e-3 m/s over a shot, which seldom moves a camera measurement by a pixel.
-->
<mujoco model="goalkeeper">
  <include file="common/visual.xml"/>
  <include file="common/skybox.xml"/>
  <include file="common/materials.xml"/>

  <visual>
    <!-- a dimmer headlight than common/visual.xml's: the overhead image must not saturate -->
    <headlight ambient="0.3 0.3 0.3" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/>
  </visual>

  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" gravity="0 0 -9.81">
    <flag warmstart="disable"/>
  </option>

  <custom>
    <numeric name="motor_torque_constant" data="0.08"/>  <!-- K, N m/A at the output shaft -->
    <numeric name="motor_resistance" data="10"/>         <!-- R, ohm -->
    <numeric name="bearing_friction" data="2e-4"/>       <!-- b, N m s/rad -->
    <numeric name="encoder_counts" data="4096"/>         <!-- counts per revolution -->
    <numeric name="goal_half_width" data="0.15"/>        <!-- m, the mouth is |y| < this -->
    <numeric name="field_length" data="1.25"/>           <!-- m, field x in [0, this] -->
    <numeric name="field_half_width" data="0.42"/>       <!-- m, field |y| <= this -->
  </custom>

  <asset>
    <material name="felt" rgba="0.16 0.42 0.22 1" specular="0.05"/>
    <material name="ball" rgba="0.95 0.3 0.05 1" emission="0.4" specular="0.1"/>
    <material name="net" rgba="0.85 0.85 0.88 0.35"/>
    <material name="line" rgba="0.92 0.92 0.92 1"/>
    <material name="wood" rgba="0.42 0.30 0.20 1"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0"/>
  </default>

  <worldbody>
    <light name="top_light" pos="0.55 0 2.2" dir="0 0 -1" directional="true" diffuse="0.3 0.3 0.3"
           castshadow="false"/>
    <light name="key_light" pos="0.6 -1.2 1.6" dir="0 0.6 -0.8" diffuse="0.3 0.3 0.3"/>
    <geom name="floor" type="plane" pos="0.55 0 -0.75" size="2 2 0.05" material="grid"/>

    <camera name="overhead" pos="0.525 0 1.6" xyaxes="1 0 0 0 1 0" fovy="40"/>
    <camera name="overview" pos="0.75 -1.25 0.85" xyaxes="0.972 0.233 0 -0.129 0.536 0.834" fovy="45"/>
    <camera name="tracking" mode="targetbodycom" target="ball" pos="-0.75 -0.55 0.6" fovy="40"/>

    <!-- table: the collision plane and its visual frame -->
    <geom name="table" type="plane" pos="0.55 0 0" size="0.75 0.45 0.02" material="felt"
          contype="1" conaffinity="0" friction="0.5 0.005 0.0002"/>
    <geom name="table_body" type="box" pos="0.55 0 -0.03" size="0.77 0.47 0.029" material="wood"/>
    <geom name="rail_far" type="box" pos="1.31 0 0.012" size="0.01 0.47 0.012" material="wood"/>
    <geom name="rail_left" type="box" pos="0.55 0.46 0.012" size="0.77 0.01 0.012" material="wood"/>
    <geom name="rail_right" type="box" pos="0.55 -0.46 0.012" size="0.77 0.01 0.012" material="wood"/>
    <geom name="goal_line" type="box" pos="0 0 0.0005" size="0.003 0.42 0.0005" material="line"/>
    <geom name="launch_line" type="box" pos="1.1 0 0.0005" size="0.003 0.42 0.0005" material="line"/>

    <!-- goal: posts, crossbar and net (visual) -->
    <geom name="post_left" type="cylinder" pos="0 0.155 0.05" size="0.006 0.05" material="marker"/>
    <geom name="post_right" type="cylinder" pos="0 -0.155 0.05" size="0.006 0.05" material="marker"/>
    <geom name="crossbar" type="cylinder" fromto="0 -0.155 0.1 0 0.155 0.1" size="0.006" material="marker"/>
    <geom name="net_back" type="box" pos="-0.18 0 0.05" size="0.002 0.155 0.05" material="net"/>
    <geom name="net_left" type="box" pos="-0.09 0.155 0.05" size="0.09 0.002 0.05" material="net"/>
    <geom name="net_right" type="box" pos="-0.09 -0.155 0.05" size="0.09 0.002 0.05" material="net"/>
    <geom name="motor_housing" type="cylinder" pos="-0.1 0 -0.03" size="0.025 0.03" material="housing"/>

    <body name="keeper" pos="-0.1 0 0.02">
      <joint name="keeper" type="hinge" axis="0 0 1" range="-1.1 1.1" damping="8.4e-4" armature="6e-4"/>
      <inertial pos="0.1 0 0" mass="0.12" diaginertia="5e-6 4e-4 4e-4"/>
      <geom name="hub" type="cylinder" pos="0 0 0" size="0.018 0.02" material="decoration"/>
      <geom name="arm" type="box" pos="0.1 0 0" size="0.1 0.008 0.015" material="self"
            contype="1" conaffinity="0"/>
    </body>

    <body name="ball" pos="1.1 0 0.02">
      <freejoint name="ball"/>
      <inertial pos="0 0 0" mass="0.025" diaginertia="4e-6 4e-6 4e-6"/>
      <geom name="ball" type="sphere" size="0.02" material="ball" contype="1" conaffinity="1" condim="6"
            friction="0.5 0.005 0.0002"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="motor" joint="keeper" gear="0.008" ctrlrange="-12 12" ctrllimited="true"/>
  </actuator>

  <sensor>
    <jointpos name="keeper_angle" joint="keeper"/>
    <jointvel name="keeper_velocity" joint="keeper"/>
    <actuatorfrc name="motor_torque" actuator="motor"/>
    <!-- 1 while the ball touches the arm (a position-stage sensor: the task's "block" event) -->
    <contact name="ball_on_arm" geom1="ball" geom2="arm" data="found"/>
  </sensor>
</mujoco>
