<!--
  asvsim default boat: a 2.0 m x 0.8 m twin-pontoon survey catamaran with two
  fixed stern thrusters and no sway actuator (the paper's ASV class).
  Body frame FLU, origin (CO) midships on the design waterline; SI units.
  Mass, inertia and damping are our choices (not published): derivation in
  docs/physics.md. Water-side parameters are <numeric> entries read by
  asvsim.vessel_params (names and units listed there).
-->
<mujoco model="asv">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.01" integrator="Euler" gravity="0 0 -9.81" density="0" viscosity="0"/>

  <custom>
    <numeric name="water_density" data="1000"/>
    <numeric name="hull_length" data="2.0"/>
    <numeric name="hull_x_center" data="0.0"/>
    <numeric name="pontoon_beam" data="0.24"/>
    <numeric name="pontoon_y" data="0.28 -0.28"/>
    <numeric name="keel_z" data="-0.10479"/>
    <numeric name="pontoon_height" data="0.35"/>
    <numeric name="chine_height" data="0.08"/>
    <numeric name="section_exponent" data="0.5"/>
    <numeric name="planform" data="1 0 0 0 -1"/>
    <numeric name="added_mass" data="6 60 60 1.0 12 15"/>
    <numeric name="linear_damping" data="21 120 570.5 23.26 173.8 30.0"/>
    <numeric name="surge_quadratic_damping" data="6.0"/>
    <numeric name="yaw_quadratic_damping" data="0.0"/>
    <numeric name="crossflow_cd" data="1.3"/>
    <numeric name="crossflow_draft" data="0.21"/>
    <numeric name="thruster_max_forward" data="45"/>
    <numeric name="thruster_max_reverse" data="30"/>
    <numeric name="thruster_time_constant" data="0.2"/>
    <numeric name="wind_frontal_area" data="0.25"/>
    <numeric name="wind_lateral_area" data="0.6"/>
    <numeric name="wind_cd_transverse" data="0.9"/>
    <numeric name="wind_cd_longitudinal" data="0.6"/>
    <numeric name="wind_cross_force" data="0.65"/>
    <numeric name="wind_lateral_centroid_x" data="0.0"/>
    <numeric name="wind_height" data="0.25"/>
  </custom>

  <worldbody>
    <body name="hull" pos="0 0 0">
      <freejoint name="hull"/>
      <!-- 60 kg: hull 42 kg, batteries and electronics 18 kg; CG 0.10 m above the waterline;
           radii of gyration about the CG: roll 0.35 B = 0.28 m, pitch and yaw 0.25 L = 0.5 m -->
      <inertial pos="0 0 0.10" mass="60" diaginertia="4.704 15.0 15.0"/>
      <geom name="pontoon_left" type="box" pos="0 0.28 0.07021" size="1.0 0.12 0.175"
            contype="0" conaffinity="0" rgba="0.9 0.9 0.9 1"/>
      <geom name="pontoon_right" type="box" pos="0 -0.28 0.07021" size="1.0 0.12 0.175"
            contype="0" conaffinity="0" rgba="0.9 0.9 0.9 1"/>
      <geom name="deck" type="box" pos="0 0 0.255" size="0.6 0.4 0.01"
            contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>
      <site name="imu" pos="0 0 0.15" size="0.02"/>
      <site name="gnss" pos="0.2 0 0.6" size="0.02"/>
      <site name="sounder" pos="0.3 0 -0.1" size="0.02"/>
      <site name="thruster_left" pos="-1.0 0.28 -0.15" size="0.03"/>
      <site name="thruster_right" pos="-1.0 -0.28 -0.15" size="0.03"/>
    </body>
  </worldbody>
</mujoco>
