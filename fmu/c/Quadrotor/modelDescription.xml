<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Quadrotor"
  guid="{a7aa374d-238e-4825-856b-fc75dbbee356}"
  description="Nonlinear quadrotor rigid body (Newton-Euler, unit-quaternion attitude, world z up), plus rotor layout, fixed-step RK4"
  author="quadcosim"
  version="0.1.0"
  generationTool="quadcosim"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="Quadrotor"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="fmi2_cosim.c"/>
      <File name="cosim_common.c"/>
      <File name="model.c"/>
    </SourceFiles>
  </CoSimulation>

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

  <DefaultExperiment startTime="0.0" stopTime="5.0" stepSize="0.01"/>

  <ModelVariables>
    <ScalarVariable name="f1" valueReference="0" causality="input" variability="continuous" description="rotor 1 (front, +x, clockwise) thrust command; clamped to [0, f_max]">
      <Real unit="N" start="3.4335"/>
    </ScalarVariable>
    <ScalarVariable name="f2" valueReference="1" causality="input" variability="continuous" description="rotor 2 (left, +y, counter-clockwise) thrust command; clamped to [0, f_max]">
      <Real unit="N" start="3.4335"/>
    </ScalarVariable>
    <ScalarVariable name="f3" valueReference="2" causality="input" variability="continuous" description="rotor 3 (back, -x, clockwise) thrust command; clamped to [0, f_max]">
      <Real unit="N" start="3.4335"/>
    </ScalarVariable>
    <ScalarVariable name="f4" valueReference="3" causality="input" variability="continuous" description="rotor 4 (right, -y, counter-clockwise) thrust command; clamped to [0, f_max]">
      <Real unit="N" start="3.4335"/>
    </ScalarVariable>
    <ScalarVariable name="Fx" valueReference="4" causality="input" variability="continuous" description="external force along world x (wind)">
      <Real unit="N" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="Fy" valueReference="5" causality="input" variability="continuous" description="external force along world y (wind)">
      <Real unit="N" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="Fz" valueReference="6" causality="input" variability="continuous" description="external force along world z, up (wind)">
      <Real unit="N" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="m" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="mass">
      <Real unit="kg" start="1.4"/>
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="gravitational acceleration (acts along world -z)">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="Ixx" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="inertia about body x">
      <Real unit="kg.m2" start="0.023"/>
    </ScalarVariable>
    <ScalarVariable name="Iyy" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="inertia about body y">
      <Real unit="kg.m2" start="0.023"/>
    </ScalarVariable>
    <ScalarVariable name="Izz" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="inertia about body z">
      <Real unit="kg.m2" start="0.046"/>
    </ScalarVariable>
    <ScalarVariable name="l" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="arm length, centre to rotor">
      <Real unit="m" start="0.225"/>
    </ScalarVariable>
    <ScalarVariable name="k_m" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="rotor reaction torque per unit thrust (yaw)">
      <Real unit="m" start="0.016"/>
    </ScalarVariable>
    <ScalarVariable name="f_max" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="maximum thrust of one rotor (default: thrust-to-weight 2)">
      <Real unit="N" start="6.867"/>
    </ScalarVariable>
    <ScalarVariable name="tau_motor" valueReference="15" causality="parameter" variability="fixed" initial="exact" description="first-order motor time constant; 0 = no lag">
      <Real unit="s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="h_internal" valueReference="16" causality="parameter" variability="fixed" initial="exact" description="fixed RK4 step, within [1e-5, 1e-2] s; the communication step must be a multiple of it, at most 10000000 steps">
      <Real unit="s" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="x0" valueReference="17" causality="parameter" variability="fixed" initial="exact" description="initial x">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="y0" valueReference="18" causality="parameter" variability="fixed" initial="exact" description="initial y">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="z0" valueReference="19" causality="parameter" variability="fixed" initial="exact" description="initial z (up)">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="vx0" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="initial world velocity x">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="vy0" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="initial world velocity y">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="vz0" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="initial world velocity z">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="phi0" valueReference="23" causality="parameter" variability="fixed" initial="exact" description="initial roll">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="theta0" valueReference="24" causality="parameter" variability="fixed" initial="exact" description="initial pitch, |theta0| &lt;= pi/2">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="psi0" valueReference="25" causality="parameter" variability="fixed" initial="exact" description="initial yaw">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="p0" valueReference="26" causality="parameter" variability="fixed" initial="exact" description="initial body rate about x">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="q0" valueReference="27" causality="parameter" variability="fixed" initial="exact" description="initial body rate about y">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="r0" valueReference="28" causality="parameter" variability="fixed" initial="exact" description="initial body rate about z">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="29" causality="output" variability="continuous" initial="calculated" description="position, world x">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="30" causality="output" variability="continuous" initial="calculated" description="position, world y">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="z" valueReference="31" causality="output" variability="continuous" initial="calculated" description="position, world z (up)">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="vx" valueReference="32" causality="output" variability="continuous" initial="calculated" description="velocity, world x">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="vy" valueReference="33" causality="output" variability="continuous" initial="calculated" description="velocity, world y">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="vz" valueReference="34" causality="output" variability="continuous" initial="calculated" description="velocity, world z">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="phi" valueReference="35" causality="output" variability="continuous" initial="calculated" description="roll (ZYX Euler of the quaternion), in (-pi, pi]; 0 at gimbal lock">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="theta" valueReference="36" causality="output" variability="continuous" initial="calculated" description="pitch (ZYX Euler of the quaternion), in [-pi/2, pi/2]">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="psi" valueReference="37" causality="output" variability="continuous" initial="calculated" description="yaw (ZYX Euler of the quaternion), in (-pi, pi]; the combined angle at gimbal lock">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="phi_dot" valueReference="38" causality="output" variability="continuous" initial="calculated" description="roll angle rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="theta_dot" valueReference="39" causality="output" variability="continuous" initial="calculated" description="pitch angle rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="psi_dot" valueReference="40" causality="output" variability="continuous" initial="calculated" description="yaw angle rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="p" valueReference="41" causality="output" variability="continuous" initial="calculated" description="body rate about body x">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="q" valueReference="42" causality="output" variability="continuous" initial="calculated" description="body rate about body y">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="r" valueReference="43" causality="output" variability="continuous" initial="calculated" description="body rate about body z">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="qw" valueReference="44" causality="output" variability="continuous" initial="calculated" description="attitude quaternion body to world (the integrated state, continuous in time), scalar part">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="qx" valueReference="45" causality="output" variability="continuous" initial="calculated" description="attitude quaternion, x">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="qy" valueReference="46" causality="output" variability="continuous" initial="calculated" description="attitude quaternion, y">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="qz" valueReference="47" causality="output" variability="continuous" initial="calculated" description="attitude quaternion, z">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="U1" valueReference="48" causality="output" variability="continuous" initial="calculated" description="applied total thrust along body z">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="U2" valueReference="49" causality="output" variability="continuous" initial="calculated" description="applied torque about body x (roll)">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="U3" valueReference="50" causality="output" variability="continuous" initial="calculated" description="applied torque about body y (pitch)">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="U4" valueReference="51" causality="output" variability="continuous" initial="calculated" description="applied torque about body z (yaw)">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="ax" valueReference="52" causality="output" variability="continuous" initial="calculated" description="world-frame acceleration x">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="ay" valueReference="53" causality="output" variability="continuous" initial="calculated" description="world-frame acceleration y">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="az" valueReference="54" causality="output" variability="continuous" initial="calculated" description="world-frame acceleration z">
      <Real unit="m/s2"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
