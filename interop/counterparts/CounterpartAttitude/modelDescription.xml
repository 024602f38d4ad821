<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="CounterpartAttitude" guid="{9e3a47c2-61b8-4f0d-8c15-3d7f2b9a5e60}"
  description="Quaternion backstepping attitude controller with integral action (Madeiras et al., Drones 2024, Section 3.3) in C, with Simulink-style bus-flattened names; NED/FRD frames, scalar-first quaternions"
  generationTool="quadfmu counterparts (hand-written C)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="CounterpartAttitude" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true" providesDirectionalDerivative="false" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="1/s2"><BaseUnit s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="m/s3"><BaseUnit m="1" s="-3"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="rad/s2"><BaseUnit rad="1" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="J[1,1]" valueReference="0" causality="parameter" variability="fixed" description="inertia tensor the law assumes, row 1 column 1, body FRD axes"><Real start="0.0022" unit="kg.m2"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="J[1,2]" valueReference="1" causality="parameter" variability="fixed" description="inertia tensor the law assumes, row 1 column 2, body FRD axes"><Real start="0.0" unit="kg.m2"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="J[1,3]" valueReference="2" causality="parameter" variability="fixed" description="inertia tensor the law assumes, row 1 column 3, body FRD axes"><Real start="0.0" unit="kg.m2"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="J[2,1]" valueReference="3" causality="parameter" variability="fixed" description="inertia tensor the law assumes, row 2 column 1, body FRD axes"><Real start="0.0" unit="kg.m2"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="J[2,2]" valueReference="4" causality="parameter" variability="fixed" description="inertia tensor the law assumes, row 2 column 2, body FRD axes"><Real start="0.0029" unit="kg.m2"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="J[2,3]" valueReference="5" causality="parameter" variability="fixed" description="inertia tensor the law assumes, row 2 column 3, body FRD axes"><Real start="0.0" unit="kg.m2"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="J[3,1]" valueReference="6" causality="parameter" variability="fixed" description="inertia tensor the law assumes, row 3 column 1, body FRD axes"><Real start="0.0" unit="kg.m2"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="J[3,2]" valueReference="7" causality="parameter" variability="fixed" description="inertia tensor the law assumes, row 3 column 2, body FRD axes"><Real start="0.0" unit="kg.m2"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="J[3,3]" valueReference="8" causality="parameter" variability="fixed" description="inertia tensor the law assumes, row 3 column 3, body FRD axes"><Real start="0.0053" unit="kg.m2"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="g" valueReference="9" causality="parameter" variability="fixed" description="gravitational acceleration the law assumes"><Real start="9.81" unit="m/s2"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="k1" valueReference="10" causality="parameter" variability="fixed" description="coupling gain k1 of the backstepping law"><Real start="0.02" unit="1"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="K_w[1]" valueReference="11" causality="parameter" variability="fixed" description="rate gain K_omega, diagonal entry 1 (body axis x)"><Real start="1.0922322797039685" unit="1/s"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="K_w[2]" valueReference="12" causality="parameter" variability="fixed" description="rate gain K_omega, diagonal entry 2 (body axis y)"><Real start="1.0922322797039685" unit="1/s"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="K_w[3]" valueReference="13" causality="parameter" variability="fixed" description="rate gain K_omega, diagonal entry 3 (body axis z)"><Real start="1.0933546287438791" unit="1/s"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="K_q[1]" valueReference="14" causality="parameter" variability="fixed" description="quaternion gain K_q, diagonal entry 1 (body axis x)"><Real start="234.08189627310924" unit="1/s"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="K_q[2]" valueReference="15" causality="parameter" variability="fixed" description="quaternion gain K_q, diagonal entry 2 (body axis y)"><Real start="234.08189627310924" unit="1/s"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="K_q[3]" valueReference="16" causality="parameter" variability="fixed" description="quaternion gain K_q, diagonal entry 3 (body axis z)"><Real start="82.4755995399255" unit="1/s"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="K_i[1]" valueReference="17" causality="parameter" variability="fixed" description="integral gain K_i, diagonal entry 1 (body axis x)"><Real start="91.55561674766044" unit="1/s2"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="K_i[2]" valueReference="18" causality="parameter" variability="fixed" description="integral gain K_i, diagonal entry 2 (body axis y)"><Real start="91.55561674766044" unit="1/s2"/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="K_i[3]" valueReference="19" causality="parameter" variability="fixed" description="integral gain K_i, diagonal entry 3 (body axis z)"><Real start="32.33657052327662" unit="1/s2"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="state.q[1]" valueReference="20" causality="input" variability="continuous" description="measured attitude quaternion body FRD to world NED, scalar first: q[1] is the scalar part"><Real start="1.0" unit="1"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="state.q[2]" valueReference="21" causality="input" variability="continuous" description="measured attitude quaternion body FRD to world NED, scalar first: q[2] is the x component"><Real start="0" unit="1"/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="state.q[3]" valueReference="22" causality="input" variability="continuous" description="measured attitude quaternion body FRD to world NED, scalar first: q[3] is the y component"><Real start="0" unit="1"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="state.q[4]" valueReference="23" causality="input" variability="continuous" description="measured attitude quaternion body FRD to world NED, scalar first: q[4] is the z component"><Real start="0" unit="1"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="state.w[1]" valueReference="24" causality="input" variability="continuous" description="measured angular velocity, body frame FRD, x component"><Real start="0.0" unit="rad/s"/></ScalarVariable>
    <!-- 26 --><ScalarVariable name="state.w[2]" valueReference="25" causality="input" variability="continuous" description="measured angular velocity, body frame FRD, y component"><Real start="0.0" unit="rad/s"/></ScalarVariable>
    <!-- 27 --><ScalarVariable name="state.w[3]" valueReference="26" causality="input" variability="continuous" description="measured angular velocity, body frame FRD, z component"><Real start="0.0" unit="rad/s"/></ScalarVariable>
    <!-- 28 --><ScalarVariable name="attitude_ref.q_d[1]" valueReference="27" causality="input" variability="continuous" description="desired attitude quaternion body to world NED, scalar first: q_d[1] is the scalar part"><Real start="1.0" unit="1"/></ScalarVariable>
    <!-- 29 --><ScalarVariable name="attitude_ref.q_d[2]" valueReference="28" causality="input" variability="continuous" description="desired attitude quaternion body to world NED, scalar first: q_d[2] is the x component"><Real start="0" unit="1"/></ScalarVariable>
    <!-- 30 --><ScalarVariable name="attitude_ref.q_d[3]" valueReference="29" causality="input" variability="continuous" description="desired attitude quaternion body to world NED, scalar first: q_d[3] is the y component"><Real start="0" unit="1"/></ScalarVariable>
    <!-- 31 --><ScalarVariable name="attitude_ref.q_d[4]" valueReference="30" causality="input" variability="continuous" description="desired attitude quaternion body to world NED, scalar first: q_d[4] is the z component"><Real start="0" unit="1"/></ScalarVariable>
    <!-- 32 --><ScalarVariable name="attitude_ref.w_d[1]" valueReference="31" causality="input" variability="continuous" description="desired angular velocity, body frame of q_d (FRD), x component"><Real start="0.0" unit="rad/s"/></ScalarVariable>
    <!-- 33 --><ScalarVariable name="attitude_ref.w_d[2]" valueReference="32" causality="input" variability="continuous" description="desired angular velocity, body frame of q_d (FRD), y component"><Real start="0.0" unit="rad/s"/></ScalarVariable>
    <!-- 34 --><ScalarVariable name="attitude_ref.w_d[3]" valueReference="33" causality="input" variability="continuous" description="desired angular velocity, body frame of q_d (FRD), z component"><Real start="0.0" unit="rad/s"/></ScalarVariable>
    <!-- 35 --><ScalarVariable name="attitude_ref.w_d_dot[1]" valueReference="34" causality="input" variability="continuous" description="desired angular acceleration, body frame of q_d (FRD), x component"><Real start="0.0" unit="rad/s2"/></ScalarVariable>
    <!-- 36 --><ScalarVariable name="attitude_ref.w_d_dot[2]" valueReference="35" causality="input" variability="continuous" description="desired angular acceleration, body frame of q_d (FRD), y component"><Real start="0.0" unit="rad/s2"/></ScalarVariable>
    <!-- 37 --><ScalarVariable name="attitude_ref.w_d_dot[3]" valueReference="36" causality="input" variability="continuous" description="desired angular acceleration, body frame of q_d (FRD), z component"><Real start="0.0" unit="rad/s2"/></ScalarVariable>
    <!-- 38 --><ScalarVariable name="coupling.K_delta[1]" valueReference="37" causality="input" variability="continuous" description="backstepping coupling gain K_Delta^T, body frame FRD, x component"><Real start="0.0" unit="m/s"/></ScalarVariable>
    <!-- 39 --><ScalarVariable name="coupling.K_delta[2]" valueReference="38" causality="input" variability="continuous" description="backstepping coupling gain K_Delta^T, body frame FRD, y component"><Real start="0.0" unit="m/s"/></ScalarVariable>
    <!-- 40 --><ScalarVariable name="coupling.K_delta[3]" valueReference="39" causality="input" variability="continuous" description="backstepping coupling gain K_Delta^T, body frame FRD, z component"><Real start="0.0" unit="m/s"/></ScalarVariable>
    <!-- 41 --><ScalarVariable name="coupling.K_delta_dot[1]" valueReference="40" causality="input" variability="continuous" description="time derivative of K_delta, body frame FRD, x component"><Real start="0.0" unit="m/s2"/></ScalarVariable>
    <!-- 42 --><ScalarVariable name="coupling.K_delta_dot[2]" valueReference="41" causality="input" variability="continuous" description="time derivative of K_delta, body frame FRD, y component"><Real start="0.0" unit="m/s2"/></ScalarVariable>
    <!-- 43 --><ScalarVariable name="coupling.K_delta_dot[3]" valueReference="42" causality="input" variability="continuous" description="time derivative of K_delta, body frame FRD, z component"><Real start="0.0" unit="m/s2"/></ScalarVariable>
    <!-- 44 --><ScalarVariable name="coupling.a_d[1]" valueReference="43" causality="input" variability="continuous" description="desired acceleration, world frame NED, north component"><Real start="0.0" unit="m/s2"/></ScalarVariable>
    <!-- 45 --><ScalarVariable name="coupling.a_d[2]" valueReference="44" causality="input" variability="continuous" description="desired acceleration, world frame NED, east component"><Real start="0.0" unit="m/s2"/></ScalarVariable>
    <!-- 46 --><ScalarVariable name="coupling.a_d[3]" valueReference="45" causality="input" variability="continuous" description="desired acceleration, world frame NED, down component"><Real start="0.0" unit="m/s2"/></ScalarVariable>
    <!-- 47 --><ScalarVariable name="coupling.j_d[1]" valueReference="46" causality="input" variability="continuous" description="desired jerk, world frame NED, north component"><Real start="0.0" unit="m/s3"/></ScalarVariable>
    <!-- 48 --><ScalarVariable name="coupling.j_d[2]" valueReference="47" causality="input" variability="continuous" description="desired jerk, world frame NED, east component"><Real start="0.0" unit="m/s3"/></ScalarVariable>
    <!-- 49 --><ScalarVariable name="coupling.j_d[3]" valueReference="48" causality="input" variability="continuous" description="desired jerk, world frame NED, down component"><Real start="0.0" unit="m/s3"/></ScalarVariable>
    <!-- 50 --><ScalarVariable name="attitude_cmd.tau[1]" valueReference="49" causality="output" variability="continuous" initial="calculated" description="torque command, body frame FRD, x component"><Real unit="N.m"/></ScalarVariable>
    <!-- 51 --><ScalarVariable name="attitude_cmd.tau[2]" valueReference="50" causality="output" variability="continuous" initial="calculated" description="torque command, body frame FRD, y component"><Real unit="N.m"/></ScalarVariable>
    <!-- 52 --><ScalarVariable name="attitude_cmd.tau[3]" valueReference="51" causality="output" variability="continuous" initial="calculated" description="torque command, body frame FRD, z component"><Real unit="N.m"/></ScalarVariable>
    <!-- 53 --><ScalarVariable name="attitude_cmd.e_q[1]" valueReference="52" causality="output" variability="continuous" initial="calculated" description="attitude error quaternion q_d^-1 (x) q, scalar first: e_q[1] is the scalar part"><Real unit="1"/></ScalarVariable>
    <!-- 54 --><ScalarVariable name="attitude_cmd.e_q[2]" valueReference="53" causality="output" variability="continuous" initial="calculated" description="attitude error quaternion q_d^-1 (x) q, scalar first: e_q[2] is the x component"><Real unit="1"/></ScalarVariable>
    <!-- 55 --><ScalarVariable name="attitude_cmd.e_q[3]" valueReference="54" causality="output" variability="continuous" initial="calculated" description="attitude error quaternion q_d^-1 (x) q, scalar first: e_q[3] is the y component"><Real unit="1"/></ScalarVariable>
    <!-- 56 --><ScalarVariable name="attitude_cmd.e_q[4]" valueReference="55" causality="output" variability="continuous" initial="calculated" description="attitude error quaternion q_d^-1 (x) q, scalar first: e_q[4] is the z component"><Real unit="1"/></ScalarVariable>
    <!-- 57 --><ScalarVariable name="attitude_cmd.e_w[1]" valueReference="56" causality="output" variability="continuous" initial="calculated" description="angular velocity error w - R~ w_d, body frame FRD, x component"><Real unit="rad/s"/></ScalarVariable>
    <!-- 58 --><ScalarVariable name="attitude_cmd.e_w[2]" valueReference="57" causality="output" variability="continuous" initial="calculated" description="angular velocity error w - R~ w_d, body frame FRD, y component"><Real unit="rad/s"/></ScalarVariable>
    <!-- 59 --><ScalarVariable name="attitude_cmd.e_w[3]" valueReference="58" causality="output" variability="continuous" initial="calculated" description="angular velocity error w - R~ w_d, body frame FRD, z component"><Real unit="rad/s"/></ScalarVariable>
    <!-- 60 --><ScalarVariable name="attitude_cmd.q_i[1]" valueReference="59" causality="output" variability="continuous" initial="calculated" description="integral of the quaternion error, body frame FRD, x component"><Real unit="s"/></ScalarVariable>
    <!-- 61 --><ScalarVariable name="attitude_cmd.q_i[2]" valueReference="60" causality="output" variability="continuous" initial="calculated" description="integral of the quaternion error, body frame FRD, y component"><Real unit="s"/></ScalarVariable>
    <!-- 62 --><ScalarVariable name="attitude_cmd.q_i[3]" valueReference="61" causality="output" variability="continuous" initial="calculated" description="integral of the quaternion error, body frame FRD, z component"><Real unit="s"/></ScalarVariable>
    <!-- 63 --><ScalarVariable name="attitude_cmd.sigma" valueReference="62" causality="output" variability="continuous" initial="calculated" description="the sign sgn(q4e(t0)) latched at the first enabled sample, 0 before it"><Real unit="1"/></ScalarVariable>
    <!-- 64 --><ScalarVariable name="use_integral" valueReference="0" causality="parameter" variability="fixed" description="integral action on the quaternion error"><Boolean start="true"/></ScalarVariable>
    <!-- 65 --><ScalarVariable name="enable" valueReference="1" causality="input" variability="discrete" description="controller active; when false the torque is 0 and the integrator holds"><Boolean start="true"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="50" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="51" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="52" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="53" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="54" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="55" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="56" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="57" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="58" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="59" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="60" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="61" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="62" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
      <Unknown index="63" dependencies="21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 65"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="50" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="51" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="52" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="53" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="54" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="55" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="56" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="57" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="58" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="59" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="60" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="61" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="62" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
      <Unknown index="63" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 64 65"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
