<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="Quadrotor"
  instantiationToken="{b8da69c1-14bc-42dc-a871-c94da31fd982}"
  description="Nonlinear quadrotor rigid body (Newton-Euler, unit-quaternion attitude, world z up), plus rotor layout, fixed-step RK4"
  author="quadcosim"
  version="0.1.0"
  generationTool="quadcosim"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="Quadrotor"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="false"
    canSerializeFMUState="false"
    providesDirectionalDerivatives="false"
    providesAdjointDerivatives="false"
    hasEventMode="false"/>

  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1"><BaseUnit/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="a refused call: what was expected, what came"/>
  </LogCategories>

  <DefaultExperiment startTime="0.0" stopTime="5.0" stepSize="0.01"/>

  <ModelVariables>
    <Float64 name="time" valueReference="55" causality="independent" variability="continuous" description="simulation time" unit="s"/>
    <Float64 name="f1" valueReference="0" causality="input" variability="continuous" description="rotor 1 (front, +x, clockwise) thrust command; clamped to [0, f_max]" unit="N" start="3.4335"/>
    <Float64 name="f2" valueReference="1" causality="input" variability="continuous" description="rotor 2 (left, +y, counter-clockwise) thrust command; clamped to [0, f_max]" unit="N" start="3.4335"/>
    <Float64 name="f3" valueReference="2" causality="input" variability="continuous" description="rotor 3 (back, -x, clockwise) thrust command; clamped to [0, f_max]" unit="N" start="3.4335"/>
    <Float64 name="f4" valueReference="3" causality="input" variability="continuous" description="rotor 4 (right, -y, counter-clockwise) thrust command; clamped to [0, f_max]" unit="N" start="3.4335"/>
    <Float64 name="Fx" valueReference="4" causality="input" variability="continuous" description="external force along world x (wind)" unit="N" start="0.0"/>
    <Float64 name="Fy" valueReference="5" causality="input" variability="continuous" description="external force along world y (wind)" unit="N" start="0.0"/>
    <Float64 name="Fz" valueReference="6" causality="input" variability="continuous" description="external force along world z, up (wind)" unit="N" start="0.0"/>
    <Float64 name="m" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="mass" unit="kg" start="1.4"/>
    <Float64 name="g" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="gravitational acceleration (acts along world -z)" unit="m/s2" start="9.81"/>
    <Float64 name="Ixx" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="inertia about body x" unit="kg.m2" start="0.023"/>
    <Float64 name="Iyy" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="inertia about body y" unit="kg.m2" start="0.023"/>
    <Float64 name="Izz" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="inertia about body z" unit="kg.m2" start="0.046"/>
    <Float64 name="l" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="arm length, centre to rotor" unit="m" start="0.225"/>
    <Float64 name="k_m" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="rotor reaction torque per unit thrust (yaw)" unit="m" start="0.016"/>
    <Float64 name="f_max" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="maximum thrust of one rotor (default: thrust-to-weight 2)" unit="N" start="6.867"/>
    <Float64 name="tau_motor" valueReference="15" causality="parameter" variability="fixed" initial="exact" description="first-order motor time constant; 0 = no lag" unit="s" start="0.0"/>
    <Float64 name="h_internal" valueReference="16" causality="parameter" variability="fixed" initial="exact" description="fixed RK4 step, within [1e-5, 1e-2] s; the communication step must be a multiple of it, at most 10000000 steps" unit="s" start="0.001"/>
    <Float64 name="x0" valueReference="17" causality="parameter" variability="fixed" initial="exact" description="initial x" unit="m" start="0.0"/>
    <Float64 name="y0" valueReference="18" causality="parameter" variability="fixed" initial="exact" description="initial y" unit="m" start="0.0"/>
    <Float64 name="z0" valueReference="19" causality="parameter" variability="fixed" initial="exact" description="initial z (up)" unit="m" start="0.0"/>
    <Float64 name="vx0" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="initial world velocity x" unit="m/s" start="0.0"/>
    <Float64 name="vy0" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="initial world velocity y" unit="m/s" start="0.0"/>
    <Float64 name="vz0" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="initial world velocity z" unit="m/s" start="0.0"/>
    <Float64 name="phi0" valueReference="23" causality="parameter" variability="fixed" initial="exact" description="initial roll" unit="rad" start="0.0"/>
    <Float64 name="theta0" valueReference="24" causality="parameter" variability="fixed" initial="exact" description="initial pitch, |theta0| &lt;= pi/2" unit="rad" start="0.0"/>
    <Float64 name="psi0" valueReference="25" causality="parameter" variability="fixed" initial="exact" description="initial yaw" unit="rad" start="0.0"/>
    <Float64 name="p0" valueReference="26" causality="parameter" variability="fixed" initial="exact" description="initial body rate about x" unit="rad/s" start="0.0"/>
    <Float64 name="q0" valueReference="27" causality="parameter" variability="fixed" initial="exact" description="initial body rate about y" unit="rad/s" start="0.0"/>
    <Float64 name="r0" valueReference="28" causality="parameter" variability="fixed" initial="exact" description="initial body rate about z" unit="rad/s" start="0.0"/>
    <Float64 name="x" valueReference="29" causality="output" variability="continuous" initial="calculated" description="position, world x" unit="m"/>
    <Float64 name="y" valueReference="30" causality="output" variability="continuous" initial="calculated" description="position, world y" unit="m"/>
    <Float64 name="z" valueReference="31" causality="output" variability="continuous" initial="calculated" description="position, world z (up)" unit="m"/>
    <Float64 name="vx" valueReference="32" causality="output" variability="continuous" initial="calculated" description="velocity, world x" unit="m/s"/>
    <Float64 name="vy" valueReference="33" causality="output" variability="continuous" initial="calculated" description="velocity, world y" unit="m/s"/>
    <Float64 name="vz" valueReference="34" causality="output" variability="continuous" initial="calculated" description="velocity, world z" unit="m/s"/>
    <Float64 name="phi" valueReference="35" causality="output" variability="continuous" initial="calculated" description="roll (ZYX Euler of the quaternion), in (-pi, pi]; 0 at gimbal lock" unit="rad"/>
    <Float64 name="theta" valueReference="36" causality="output" variability="continuous" initial="calculated" description="pitch (ZYX Euler of the quaternion), in [-pi/2, pi/2]" unit="rad"/>
    <Float64 name="psi" valueReference="37" causality="output" variability="continuous" initial="calculated" description="yaw (ZYX Euler of the quaternion), in (-pi, pi]; the combined angle at gimbal lock" unit="rad"/>
    <Float64 name="phi_dot" valueReference="38" causality="output" variability="continuous" initial="calculated" description="roll angle rate" unit="rad/s"/>
    <Float64 name="theta_dot" valueReference="39" causality="output" variability="continuous" initial="calculated" description="pitch angle rate" unit="rad/s"/>
    <Float64 name="psi_dot" valueReference="40" causality="output" variability="continuous" initial="calculated" description="yaw angle rate" unit="rad/s"/>
    <Float64 name="p" valueReference="41" causality="output" variability="continuous" initial="calculated" description="body rate about body x" unit="rad/s"/>
    <Float64 name="q" valueReference="42" causality="output" variability="continuous" initial="calculated" description="body rate about body y" unit="rad/s"/>
    <Float64 name="r" valueReference="43" causality="output" variability="continuous" initial="calculated" description="body rate about body z" unit="rad/s"/>
    <Float64 name="qw" valueReference="44" causality="output" variability="continuous" initial="calculated" description="attitude quaternion body to world (the integrated state, continuous in time), scalar part" unit="1"/>
    <Float64 name="qx" valueReference="45" causality="output" variability="continuous" initial="calculated" description="attitude quaternion, x" unit="1"/>
    <Float64 name="qy" valueReference="46" causality="output" variability="continuous" initial="calculated" description="attitude quaternion, y" unit="1"/>
    <Float64 name="qz" valueReference="47" causality="output" variability="continuous" initial="calculated" description="attitude quaternion, z" unit="1"/>
    <Float64 name="U1" valueReference="48" causality="output" variability="continuous" initial="calculated" description="applied total thrust along body z" unit="N"/>
    <Float64 name="U2" valueReference="49" causality="output" variability="continuous" initial="calculated" description="applied torque about body x (roll)" unit="N.m"/>
    <Float64 name="U3" valueReference="50" causality="output" variability="continuous" initial="calculated" description="applied torque about body y (pitch)" unit="N.m"/>
    <Float64 name="U4" valueReference="51" causality="output" variability="continuous" initial="calculated" description="applied torque about body z (yaw)" unit="N.m"/>
    <Float64 name="ax" valueReference="52" causality="output" variability="continuous" initial="calculated" description="world-frame acceleration x" unit="m/s2"/>
    <Float64 name="ay" valueReference="53" causality="output" variability="continuous" initial="calculated" description="world-frame acceleration y" unit="m/s2"/>
    <Float64 name="az" valueReference="54" causality="output" variability="continuous" initial="calculated" description="world-frame acceleration z" unit="m/s2"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="29"/>
    <Output valueReference="30"/>
    <Output valueReference="31"/>
    <Output valueReference="32"/>
    <Output valueReference="33"/>
    <Output valueReference="34"/>
    <Output valueReference="35"/>
    <Output valueReference="36"/>
    <Output valueReference="37"/>
    <Output valueReference="38"/>
    <Output valueReference="39"/>
    <Output valueReference="40"/>
    <Output valueReference="41"/>
    <Output valueReference="42"/>
    <Output valueReference="43"/>
    <Output valueReference="44"/>
    <Output valueReference="45"/>
    <Output valueReference="46"/>
    <Output valueReference="47"/>
    <Output valueReference="48"/>
    <Output valueReference="49"/>
    <Output valueReference="50"/>
    <Output valueReference="51"/>
    <Output valueReference="52"/>
    <Output valueReference="53"/>
    <Output valueReference="54"/>
    <InitialUnknown valueReference="29"/>
    <InitialUnknown valueReference="30"/>
    <InitialUnknown valueReference="31"/>
    <InitialUnknown valueReference="32"/>
    <InitialUnknown valueReference="33"/>
    <InitialUnknown valueReference="34"/>
    <InitialUnknown valueReference="35"/>
    <InitialUnknown valueReference="36"/>
    <InitialUnknown valueReference="37"/>
    <InitialUnknown valueReference="38"/>
    <InitialUnknown valueReference="39"/>
    <InitialUnknown valueReference="40"/>
    <InitialUnknown valueReference="41"/>
    <InitialUnknown valueReference="42"/>
    <InitialUnknown valueReference="43"/>
    <InitialUnknown valueReference="44"/>
    <InitialUnknown valueReference="45"/>
    <InitialUnknown valueReference="46"/>
    <InitialUnknown valueReference="47"/>
    <InitialUnknown valueReference="48"/>
    <InitialUnknown valueReference="49"/>
    <InitialUnknown valueReference="50"/>
    <InitialUnknown valueReference="51"/>
    <InitialUnknown valueReference="52"/>
    <InitialUnknown valueReference="53"/>
    <InitialUnknown valueReference="54"/>
  </ModelStructure>

</fmiModelDescription>
