<!--
  Fossen's Otter USV (Fossen 2021; MSS toolbox), converted once from his
  NED/FRD body frame to our FLU frame by asvsim.physics.otter_reference.flu_model_values
  (tested in tests/physics/test_vessel_otter.py). Origin (CO) midships on the waterline.
  Hull 55 kg + payload 25 kg. Inertia: Fossen's Ig (about the combined CG, FLU);
  added mass and damping: his "best practice" values. The planform is a
  quadratic fitted to his waterplane area and longitudinal inertia, with the
  centre of flotation under the CG (he puts it 0.2 m aft, which a hull
  integrated from its geometry could not balance); see docs/physics.md.
  Cross-flow C_d: Hoerner's curve at B_pont/2T = 0.641. Windage: our estimate (the
  reference model has none). Manoeuvres against Fossen's model: docs/physics.md.
-->
<mujoco model="otter">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.01" integrator="Euler" gravity="0 0 -9.81" density="0" viscosity="0"/>

  <custom>
    <numeric name="water_density" data="1025"/>
    <numeric name="hull_length" data="2.0"/>
    <numeric name="hull_x_center" data="0.0"/>
    <numeric name="pontoon_beam" data="0.25"/>
    <numeric name="pontoon_y" data="0.395 -0.395"/>
    <numeric name="keel_z" data="-0.19512195"/>
    <numeric name="pontoon_height" data="0.4"/>
    <numeric name="chine_height" data="0.15609756"/>
    <numeric name="section_exponent" data="1.4"/>
    <numeric name="planform" data="0.62155469 0.34453125 0.38533594"/>
    <numeric name="added_mass" data="5.5 82.5 55.0 3.335784 17.213359 25.673569"/>
    <numeric name="linear_damping" data="77.554432 162.5 605.403884 62.065416 266.597002 42.65145"/>
    <numeric name="surge_quadratic_damping" data="0.0"/>
    <numeric name="yaw_quadratic_damping" data="426.5145"/>
    <numeric name="crossflow_cd" data="1.0042"/>
    <numeric name="crossflow_draft" data="0.19512195"/>
    <numeric name="thruster_max_forward" data="119.6109268"/>
    <numeric name="thruster_max_reverse" data="66.65992605"/>
    <numeric name="thruster_time_constant" data="0.1"/>
    <numeric name="wind_frontal_area" data="0.25"/>
    <numeric name="wind_lateral_area" data="0.45"/>
    <numeric name="wind_cd_transverse" data="0.9"/>
    <numeric name="wind_cd_longitudinal" data="0.6"/>
    <numeric name="wind_cross_force" data="0.65"/>
    <numeric name="wind_lateral_centroid_x" data="0.0"/>
    <numeric name="wind_height" data="0.25"/>
  </custom>

  <worldbody>
    <body name="hull" pos="0 0 0">
      <freejoint name="hull"/>
      <inertial pos="0.153125 0 0.246875" mass="80"
                fullinertia="16.67891961 21.51669922 15.10209961 0 -2.51665039 0"/>
      <geom name="pontoon_left" type="box" pos="0 0.395 0.00488" size="1.0 0.125 0.2"
            contype="0" conaffinity="0" rgba="0.95 0.75 0.1 1"/>
      <geom name="pontoon_right" type="box" pos="0 -0.395 0.00488" size="1.0 0.125 0.2"
            contype="0" conaffinity="0" rgba="0.95 0.75 0.1 1"/>
      <geom name="deck" type="box" pos="0.1 0 0.22" size="0.5 0.4 0.02"
            contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
      <site name="imu" pos="0 0 0.25" size="0.02"/>
      <site name="gnss" pos="0.3 0 0.6" size="0.02"/>
      <site name="sounder" pos="0.5 0 -0.15" size="0.02"/>
      <site name="thruster_left" pos="-1.0 0.395 0" size="0.03"/>
      <site name="thruster_right" pos="-1.0 -0.395 0" size="0.03"/>
    </body>
  </worldbody>
</mujoco>
