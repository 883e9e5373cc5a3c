<!--
  Scene: the REMUS 100 (remus100.xml) in open water. MuJoCo world is z-up (x north, y west,
  z up); the water surface is the plane z = 0 (the plugin's free surface, config key surface) and
  the seabed lies at 30 m depth. Visual only by default: contacts are disabled in remus100.xml,
  planes have contype 0 (a scenario's environment.floor_depth makes the seabed a rigid floor). The planes' third
  size (10 m) is their drawing-grid spacing: a fine grid makes software rendering ~6x slower.
-->
<mujoco model="remus100_scene">
  <include file="remus100.xml"/>

  <!-- extent sets the length scale of the visual settings below (MuJoCo scales fog, znear and
       zfar by it; left to the compiler it would be the 200 m planes): fog from 4 to 40 m -->
  <statistic extent="2" center="0 0 -5"/>

  <visual>
    <global offwidth="1280" offheight="960" elevation="-20" azimuth="150"/>
    <map fogstart="2" fogend="20" znear="0.01" zfar="150"/>
    <rgba fog="0.02 0.22 0.32 1" haze="0.05 0.3 0.4 1"/>
    <headlight ambient="0.35 0.4 0.45" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <quality shadowsize="0"/>
  </visual>

  <asset>
    <texture name="water_sky" type="skybox" builtin="gradient" rgb1="0.15 0.45 0.6" rgb2="0.0 0.08 0.15"
             width="256" height="256"/>
    <texture name="sand" type="2d" builtin="checker" rgb1="0.55 0.5 0.38" rgb2="0.5 0.45 0.33"
             width="256" height="256" mark="random" random="0.05" markrgb="0.6 0.55 0.45"/>
    <material name="seabed" texture="sand" texrepeat="40 40" reflectance="0"/>
    <material name="surface" rgba="0.3 0.6 0.8 0.35" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 10" dir="0 0.2 -1" castshadow="false"
           diffuse="0.6 0.65 0.7" specular="0.1 0.1 0.1"/>
    <light name="fill" directional="true" pos="0 0 10" dir="0.3 -0.3 -1" castshadow="false"
           diffuse="0.25 0.3 0.35" specular="0 0 0"/>
    <geom name="water_surface" type="plane" size="200 200 10" pos="0 0 0" material="surface"
          contype="0" conaffinity="0" group="1"/>
    <!-- seabed: visual at 30 m unless a scenario sets environment.floor_depth; then it is moved
         there and collides with the hull capsule (auv_env/sim/environment.py), with this friction
         (sliding, torsional, rolling: a hull on sand, project choice, no data in [P]/[C]) and
         MuJoCo's default contact softness -->
    <geom name="seabed" type="plane" size="200 200 10" pos="0 0 -30" material="seabed"
          contype="0" conaffinity="0" group="1" friction="0.5 0.005 0.0001" solref="0.02 1"/>
    <!-- cameras follow the vehicle's centre of mass (the only mass in the scene) with fixed
         world orientation: chase from behind and above, side from starboard -->
    <camera name="chase" mode="trackcom" pos="-2.2 0 -4.3" xyaxes="0 -1 0 0.3 0 1" fovy="50"/>
    <camera name="side" mode="trackcom" pos="0 -2.6 -5" xyaxes="1 0 0 0 0 1" fovy="50"/>
  </worldbody>
</mujoco>
