<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="CounterpartPlant" guid="{5b0c1d64-3f5e-4d2a-9a61-0c28a1e7c0a1}"
  description="Quadrotor rigid body in the conventions of a Modelica/Simulink export: ENU world, FLU body, scalar-first quaternion, world-frame velocity, Euler angle outputs, four rotor speeds in; Dormand-Prince 5(4) integrator"
  generationTool="quadfmu counterparts (hand-written C)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="CounterpartPlant" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true" providesDirectionalDerivative="false" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="N.m.s2/rad2"><BaseUnit kg="1" m="2" rad="-2"/></Unit>
    <Unit name="N.s2/rad2"><BaseUnit kg="1" m="1" rad="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="m" valueReference="0" causality="parameter" variability="fixed" description="vehicle mass"><Real start="0.55" unit="kg"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="J[1,1]" valueReference="1" causality="parameter" variability="fixed" description="inertia tensor, row 1 column 1, body FLU axes"><Real start="0.0022" unit="kg.m2"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="J[1,2]" valueReference="2" causality="parameter" variability="fixed" description="inertia tensor, row 1 column 2, body FLU axes"><Real start="0.0" unit="kg.m2"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="J[1,3]" valueReference="3" causality="parameter" variability="fixed" description="inertia tensor, row 1 column 3, body FLU axes"><Real start="0.0" unit="kg.m2"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="J[2,1]" valueReference="4" causality="parameter" variability="fixed" description="inertia tensor, row 2 column 1, body FLU axes"><Real start="0.0" unit="kg.m2"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="J[2,2]" valueReference="5" causality="parameter" variability="fixed" description="inertia tensor, row 2 column 2, body FLU axes"><Real start="0.0029" unit="kg.m2"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="J[2,3]" valueReference="6" causality="parameter" variability="fixed" description="inertia tensor, row 2 column 3, body FLU axes"><Real start="0.0" unit="kg.m2"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="J[3,1]" valueReference="7" causality="parameter" variability="fixed" description="inertia tensor, row 3 column 1, body FLU axes"><Real start="0.0" unit="kg.m2"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="J[3,2]" valueReference="8" causality="parameter" variability="fixed" description="inertia tensor, row 3 column 2, body FLU axes"><Real start="0.0" unit="kg.m2"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="J[3,3]" valueReference="9" causality="parameter" variability="fixed" description="inertia tensor, row 3 column 3, body FLU axes"><Real start="0.0053" unit="kg.m2"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="g" valueReference="10" causality="parameter" variability="fixed" description="gravitational acceleration, along -z of the ENU world frame"><Real start="9.81" unit="m/s2"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="k_f" valueReference="11" causality="parameter" variability="fixed" description="rotor thrust coefficient: thrust k_f omega^2 per rotor"><Real start="1e-05" unit="N.s2/rad2"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="k_m" valueReference="12" causality="parameter" variability="fixed" description="rotor drag torque coefficient: torque k_m omega^2 per rotor"><Real start="1.3e-07" unit="N.m.s2/rad2"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="l" valueReference="13" causality="parameter" variability="fixed" description="arm length, centre of mass to each rotor axis (X layout)"><Real start="0.18" unit="m"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="r_start[1]" valueReference="14" causality="parameter" variability="fixed" description="initial position x, world frame ENU (z up)"><Real start="0.0" unit="m"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="r_start[2]" valueReference="15" causality="parameter" variability="fixed" description="initial position y, world frame ENU (z up)"><Real start="0.0" unit="m"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="r_start[3]" valueReference="16" causality="parameter" variability="fixed" description="initial position z, world frame ENU (z up)"><Real start="0.0" unit="m"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="q_start[1]" valueReference="17" causality="parameter" variability="fixed" description="initial attitude quaternion body FLU to world ENU, scalar first: q_start[1] is the scalar part"><Real start="1.0" unit="1"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="q_start[2]" valueReference="18" causality="parameter" variability="fixed" description="initial attitude quaternion body FLU to world ENU, scalar first: q_start[2] is the x component"><Real start="0.0" unit="1"/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="q_start[3]" valueReference="19" causality="parameter" variability="fixed" description="initial attitude quaternion body FLU to world ENU, scalar first: q_start[3] is the y component"><Real start="0.0" unit="1"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="q_start[4]" valueReference="20" causality="parameter" variability="fixed" description="initial attitude quaternion body FLU to world ENU, scalar first: q_start[4] is the z component"><Real start="0.0" unit="1"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="rtol" valueReference="21" causality="parameter" variability="fixed" description="relative tolerance of the Dormand-Prince integrator"><Real start="1e-10" unit="1"/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="atol" valueReference="22" causality="parameter" variability="fixed" description="absolute tolerance of the Dormand-Prince integrator"><Real start="1e-12" unit="1"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="omega[1]" valueReference="23" causality="input" variability="continuous" description="speed of rotor 1 (front-left, clockwise seen from above)"><Real start="0.0" unit="rad/s"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="omega[2]" valueReference="24" causality="input" variability="continuous" description="speed of rotor 2 (front-right, anticlockwise)"><Real start="0.0" unit="rad/s"/></ScalarVariable>
    <!-- 26 --><ScalarVariable name="omega[3]" valueReference="25" causality="input" variability="continuous" description="speed of rotor 3 (rear-right, clockwise)"><Real start="0.0" unit="rad/s"/></ScalarVariable>
    <!-- 27 --><ScalarVariable name="omega[4]" valueReference="26" causality="input" variability="continuous" description="speed of rotor 4 (rear-left, anticlockwise)"><Real start="0.0" unit="rad/s"/></ScalarVariable>
    <!-- 28 --><ScalarVariable name="r[1]" valueReference="27" causality="output" variability="continuous" initial="calculated" description="position, east component, world frame ENU"><Real unit="m"/></ScalarVariable>
    <!-- 29 --><ScalarVariable name="r[2]" valueReference="28" causality="output" variability="continuous" initial="calculated" description="position, north component, world frame ENU"><Real unit="m"/></ScalarVariable>
    <!-- 30 --><ScalarVariable name="r[3]" valueReference="29" causality="output" variability="continuous" initial="calculated" description="position, up component, world frame ENU"><Real unit="m"/></ScalarVariable>
    <!-- 31 --><ScalarVariable name="v[1]" valueReference="30" causality="output" variability="continuous" initial="calculated" description="velocity in the world frame ENU (inertial), east component"><Real unit="m/s"/></ScalarVariable>
    <!-- 32 --><ScalarVariable name="v[2]" valueReference="31" causality="output" variability="continuous" initial="calculated" description="velocity in the world frame ENU (inertial), north component"><Real unit="m/s"/></ScalarVariable>
    <!-- 33 --><ScalarVariable name="v[3]" valueReference="32" causality="output" variability="continuous" initial="calculated" description="velocity in the world frame ENU (inertial), up component"><Real unit="m/s"/></ScalarVariable>
    <!-- 34 --><ScalarVariable name="q[1]" valueReference="33" causality="output" variability="continuous" initial="calculated" description="attitude quaternion body FLU to world ENU, scalar first: q[1] is the scalar part"><Real unit="1"/></ScalarVariable>
    <!-- 35 --><ScalarVariable name="q[2]" valueReference="34" causality="output" variability="continuous" initial="calculated" description="attitude quaternion body FLU to world ENU, scalar first: q[2] is the x component"><Real unit="1"/></ScalarVariable>
    <!-- 36 --><ScalarVariable name="q[3]" valueReference="35" causality="output" variability="continuous" initial="calculated" description="attitude quaternion body FLU to world ENU, scalar first: q[3] is the y component"><Real unit="1"/></ScalarVariable>
    <!-- 37 --><ScalarVariable name="q[4]" valueReference="36" causality="output" variability="continuous" initial="calculated" description="attitude quaternion body FLU to world ENU, scalar first: q[4] is the z component"><Real unit="1"/></ScalarVariable>
    <!-- 38 --><ScalarVariable name="w[1]" valueReference="37" causality="output" variability="continuous" initial="calculated" description="angular velocity, body frame FLU, x component"><Real unit="rad/s"/></ScalarVariable>
    <!-- 39 --><ScalarVariable name="w[2]" valueReference="38" causality="output" variability="continuous" initial="calculated" description="angular velocity, body frame FLU, y component"><Real unit="rad/s"/></ScalarVariable>
    <!-- 40 --><ScalarVariable name="w[3]" valueReference="39" causality="output" variability="continuous" initial="calculated" description="angular velocity, body frame FLU, z component"><Real unit="rad/s"/></ScalarVariable>
    <!-- 41 --><ScalarVariable name="phi" valueReference="40" causality="output" variability="continuous" initial="calculated" description="roll, Z-Y-X Euler angle of R(q), ENU world and FLU body"><Real unit="rad"/></ScalarVariable>
    <!-- 42 --><ScalarVariable name="theta" valueReference="41" causality="output" variability="continuous" initial="calculated" description="pitch, Z-Y-X Euler angle of R(q), ENU world and FLU body"><Real unit="rad"/></ScalarVariable>
    <!-- 43 --><ScalarVariable name="psi" valueReference="42" causality="output" variability="continuous" initial="calculated" description="yaw, Z-Y-X Euler angle of R(q), from east anticlockwise, ENU world and FLU body"><Real unit="rad"/></ScalarVariable>
    <!-- 44 --><ScalarVariable name="ground" valueReference="0" causality="parameter" variability="fixed" description="rigid flat ground at z = 0 (ENU, z up): the vehicle rests while its thrust does not lift it"><Boolean start="true"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="28" dependencies=""/>
      <Unknown index="29" dependencies=""/>
      <Unknown index="30" dependencies=""/>
      <Unknown index="31" dependencies=""/>
      <Unknown index="32" dependencies=""/>
      <Unknown index="33" dependencies=""/>
      <Unknown index="34" dependencies=""/>
      <Unknown index="35" dependencies=""/>
      <Unknown index="36" dependencies=""/>
      <Unknown index="37" dependencies=""/>
      <Unknown index="38" dependencies=""/>
      <Unknown index="39" dependencies=""/>
      <Unknown index="40" dependencies=""/>
      <Unknown index="41" dependencies=""/>
      <Unknown index="42" dependencies=""/>
      <Unknown index="43" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="28" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="29" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="30" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="31" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="32" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="33" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="34" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="35" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="36" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="37" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="38" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="39" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="40" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="41" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="42" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
      <Unknown index="43" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 44"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
