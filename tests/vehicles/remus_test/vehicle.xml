<!--
  A TEST vehicle: the REMUS 100 of models/remus100/remus100.xml with changed numbers and names, to
  show that a vehicle is a folder and a descriptor (tests/test_vehicle.py). Not a real vehicle.
  Changed from remus100.xml: X_prop 3.86 -> 5.0 N (so the trim speed sqrt(X_prop / -X_u|u|) is
  1.7568 m/s), fin_limit 0.2374 -> 0.35 rad, thrust_max 10 -> 12 N, M_uuds -6.15 -> -7.5 kg/rad;
  the body, fin bodies, actuators and plugin sensor renamed; the hull mesh is the REMUS one.
-->
<mujoco model="remus_test">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.005" integrator="RK4" gravity="0 0 0" density="0" viscosity="0">
    <flag contact="disable"/>
  </option>
  <!-- read by the plugin: userdata[0:3] water current in NED [m/s]; userdata[3:9] external
       disturbance wrench in the body frame [X Y Z K M N] (N, N m), e.g. D_out in userdata[7] -->
  <size nuserdata="9"/>

  <extension>
    <plugin plugin="auv.remus100.hydrodynamics">
      <instance name="hydro">
        <!-- hydrostatics [C] Table 2; B: other copies of [P] give 302-310 N [R] -->
        <config key="W" value="299"/>                 <!-- weight [N] -->
        <config key="B" value="306"/>                 <!-- buoyancy [N] -->
        <config key="r_B" value="0 0 0"/>             <!-- centre of buoyancy [m] (the origin) -->
        <!-- added mass [P] via [R]; these enter the mass matrix -->
        <config key="X_udot" value="-0.93"/>          <!-- kg -->
        <config key="Y_vdot" value="-35.5"/>          <!-- kg -->
        <config key="Z_wdot" value="-35.5"/>          <!-- kg [C] -->
        <config key="K_pdot" value="-0.0704"/>        <!-- kg m^2/rad -->
        <config key="M_qdot" value="-4.88"/>          <!-- kg m^2/rad [C] -->
        <config key="N_rdot" value="-4.88"/>          <!-- kg m^2/rad -->
        <config key="Y_rdot" value="1.93"/>           <!-- kg m/rad -->
        <config key="N_vdot" value="1.93"/>           <!-- kg m/rad -->
        <config key="Z_qdot" value="-1.93"/>          <!-- kg m/rad [C] -->
        <config key="M_wdot" value="-1.93"/>          <!-- kg m [C] -->
        <!-- added-mass cross terms [P] via [R] -->
        <config key="X_wq" value="-35.5"/>            <!-- kg/rad -->
        <config key="X_qq" value="-1.93"/>            <!-- kg m/rad -->
        <config key="X_vr" value="35.5"/>             <!-- kg/rad -->
        <config key="X_rr" value="-1.93"/>            <!-- kg m/rad -->
        <config key="Y_wp" value="35.5"/>             <!-- kg/rad -->
        <config key="Y_pq" value="1.93"/>             <!-- kg m/rad -->
        <config key="Z_vp" value="-35.5"/>            <!-- kg/rad -->
        <config key="Z_rp" value="1.93"/>             <!-- kg m/rad -->
        <config key="M_vp" value="-1.93"/>            <!-- kg m/rad -->
        <config key="M_rp" value="4.86"/>             <!-- kg m^2/rad^2 -->
        <config key="N_wp" value="-1.93"/>            <!-- kg m/rad -->
        <config key="N_pq" value="-4.86"/>            <!-- kg m^2/rad^2 -->
        <!-- quadratic cross-flow drag [P] via [R]; M_q|q| from [C] -->
        <config key="X_uabsu" value="-1.62"/>         <!-- kg/m -->
        <config key="Y_vabsv" value="-131"/>          <!-- kg/m -->
        <config key="Y_rabsr" value="0.632"/>         <!-- kg m/rad^2 -->
        <config key="Z_wabsw" value="-131"/>          <!-- kg/m [C] -->
        <config key="Z_qabsq" value="-0.632"/>        <!-- kg m/rad^2 [C] -->
        <config key="K_pabsp" value="-0.130"/>        <!-- kg m^2/rad^2 -->
        <config key="M_wabsw" value="3.18"/>          <!-- kg [C] -->
        <config key="M_qabsq" value="-188"/>          <!-- kg m^2/rad^2 [C] -->
        <config key="N_vabsv" value="-3.18"/>         <!-- kg -->
        <config key="N_rabsr" value="-94"/>           <!-- kg m^2/rad^2 -->
        <!-- combined body lift, fin lift and Munk moment [P] via [R] -->
        <config key="Y_uv" value="-28.6"/>            <!-- kg/m -->
        <config key="Y_ur" value="5.22"/>             <!-- kg/rad -->
        <config key="Z_uw" value="-28.6"/>            <!-- kg/m [C] -->
        <config key="Z_uq" value="-5.22"/>            <!-- kg/rad [C] -->
        <config key="M_uw" value="24.0"/>             <!-- kg [C] -->
        <config key="M_uq" value="-2.00"/>            <!-- kg m/rad [C] -->
        <config key="N_uv" value="-24.0"/>            <!-- kg -->
        <config key="N_ur" value="-2.00"/>            <!-- kg m/rad -->
        <!-- control fins [P] via [R]; [C] prints -6.15 for Z_uu, which is M_uu_ds -->
        <config key="Y_uudr" value="9.64"/>           <!-- kg/(m rad) -->
        <config key="Z_uuds" value="-9.64"/>          <!-- kg/(m rad) -->
        <config key="M_uuds" value="-7.5"/>          <!-- kg/rad [C] -->
        <config key="N_uudr" value="-6.15"/>          <!-- kg/rad -->
        <!-- propulsion [P] via [R]: nominal thrust and the propeller roll torque at it -->
        <config key="X_prop" value="5.0"/>           <!-- N -->
        <config key="K_prop" value="-0.543"/>         <!-- N m -->
        <!-- actuator limits and servo: fins +-13.6 deg [R]; no lag, no rate limit by default -->
        <config key="fin_limit" value="0.35"/>      <!-- rad; "inf" for unlimited fins -->
        <config key="fin_tau" value="0"/>             <!-- s; first-order lag, 0 = none -->
        <config key="fin_rate" value="inf"/>          <!-- rad/s; rate limit, inf = none -->
        <config key="thrust_min" value="0"/>          <!-- N -->
        <config key="thrust_max" value="12"/>         <!-- N -->
        <!-- hull profile for the submerged volume: Myring shape [P] Table 2.1 (also drawn by
             make_hull.py); the body origin (centre of buoyancy) lies hull_x_nose aft of the nose -->
        <config key="hull_a" value="0.191"/>          <!-- m; nose length of the Myring profile -->
        <config key="hull_a_offset" value="0.0165"/>  <!-- m; nose offset -->
        <config key="hull_b" value="0.654"/>          <!-- m; cylindrical mid-body length -->
        <config key="hull_c" value="0.541"/>          <!-- m; tail length -->
        <config key="hull_c_offset" value="0.0368"/>  <!-- m; tail offset -->
        <config key="hull_n" value="2.0"/>            <!-- nose exponent -->
        <config key="hull_theta" value="0.436"/>      <!-- rad; tail half-angle -->
        <config key="hull_d" value="0.191"/>          <!-- m; maximum diameter -->
        <config key="hull_x_nose" value="0.611"/>     <!-- m; nose tip ahead of the origin [P] -->
        <config key="hull_panels" value="8"/>         <!-- Gauss-Legendre panels per hull segment -->
        <!-- the sea (environment; set by the scenario's environment and disturbance.waves tables):
             free surface at NED depth 0, on or off; wave components "none" or five numbers each:
             amplitude [m], omega [rad/s], wavenumber [rad/m], direction toward [rad, from north,
             positive east], phase [rad], each k from omega^2 = g k tanh(k h) over water_depth h (the
             floor's depth; inf: deep water, k = omega^2 / g); g for the displaced mass B / g of the Froude-Krylov force -->
        <config key="surface" value="on"/>
        <config key="waves" value="none"/>
        <config key="water_depth" value="inf"/>       <!-- m; the floor's depth under waves (inf: deep) -->
        <config key="g" value="9.81"/>                <!-- m/s^2 -->
        <config key="terms" value="all"/>             <!-- force parts applied (for ablations) -->
        <config key="stern_actuator" value="elevator"/>
        <config key="rudder_actuator" value="yaw_fin"/>
        <config key="thrust_actuator" value="prop"/>
      </instance>
    </plugin>
  </extension>

  <asset>
    <mesh name="hull" file="../../../models/remus100/assets/hull.obj"/>
    <material name="hull" rgba="0.95 0.75 0.1 1" specular="0.3" shininess="0.4"/>
    <material name="fin" rgba="0.15 0.15 0.15 1"/>
    <material name="propeller" rgba="0.3 0.3 0.3 1"/>
  </asset>

  <default>
    <default class="remus100">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom contype="1" conaffinity="1" group="3" density="0" rgba="0.5 0.5 0.9 0.3"/>
      </default>
      <site group="4" size="0.01" rgba="1 0 0 1"/>
    </default>
  </default>

  <worldbody>
    <!-- SNAME body frame; origin = centre of buoyancy. The trim keyframe puts it at 5 m depth -->
    <body name="testsub" childclass="remus100" pos="0 0 -5" quat="0 1 0 0">
      <freejoint name="root"/>
      <plugin instance="hydro"/>
      <!-- [C] Table 2: m = 30.48 kg, r_G = (0, 0, 0.0196) m; [R]: Ixx, Iyy, Izz = 0.177, 3.45, 3.45
           kg m^2 about the origin; MuJoCo wants them about the CG: minus m z_G^2 for Ixx and Iyy -->
      <inertial pos="0 0 0.0196" mass="30.48" diaginertia="0.165290803 3.438290803 3.45"/>
      <geom name="hull" class="visual" type="mesh" mesh="hull" material="hull"/>
      <geom name="hull_collision" class="collision" type="capsule" fromto="0.52 0 0 -0.63 0 0" size="0.0955"/>
      <site name="cb" pos="0 0 0"/>
      <site name="cg" pos="0 0 0.0196"/>
      <site name="imu" pos="0 0 0"/>
      <site name="pressure" pos="0 0 0"/>
      <site name="dvl" pos="0 0 0"/>
      <!-- fins at x_fin = -0.638 m [R]; welded, massless: their pose only shows the applied angle -->
      <body name="elevator_starboard" pos="-0.638 0.089 0">
        <geom class="visual" type="box" size="0.04 0.043 0.004" material="fin"/>
        <site name="fin_stern_starboard"/>
      </body>
      <body name="elevator_port" pos="-0.638 -0.089 0">
        <geom class="visual" type="box" size="0.04 0.043 0.004" material="fin"/>
        <site name="fin_stern_port"/>
      </body>
      <body name="yaw_fin_top" pos="-0.638 0 -0.089">
        <geom class="visual" type="box" size="0.04 0.004 0.043" material="fin"/>
        <site name="fin_rudder_top"/>
      </body>
      <body name="yaw_fin_bottom" pos="-0.638 0 0.089">
        <geom class="visual" type="box" size="0.04 0.004 0.043" material="fin"/>
        <site name="fin_rudder_bottom"/>
      </body>
      <body name="propeller" pos="-0.73 0 0">
        <geom class="visual" type="cylinder" size="0.05 0.006" zaxis="1 0 0" material="propeller"/>
        <site name="propeller"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- commands only: the plugin reads ctrl and applies the forces (gain 0 here) -->
    <general name="elevator" site="fin_stern_starboard" gainprm="0" ctrllimited="false"/>
    <general name="yaw_fin" site="fin_rudder_top" gainprm="0" ctrllimited="false"/>
    <general name="prop" site="propeller" gainprm="0" ctrllimited="false"/>
  </actuator>

  <sensor>
    <framepos name="pressure_pos" objtype="site" objname="pressure"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <velocimeter name="dvl_velocity" site="dvl"/>
    <plugin name="forces" instance="hydro"/>
  </sensor>

  <keyframe>
    <!-- trim: depth 5 m, level, u = sqrt(X_prop / -X_u|u|) = 1.7568 m/s, nominal thrust -->
    <key name="cruise" qpos="0 0 -5 0 1 0 0" qvel="1.7568 0 0 0 0 0" ctrl="0 0 5.0"/>
  </keyframe>
</mujoco>
