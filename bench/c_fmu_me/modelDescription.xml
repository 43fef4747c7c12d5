<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="BouncingBallME"
                     guid="{0c7e58a2-3d41-4b9a-a6f2-8e15d9b4c7a0}"
                     description="A ball bouncing on the floor, for model exchange"
                     generationTool="settle bench/c_fmu_me (hand-written C)"
                     variableNamingConvention="flat" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="BouncingBallME" canNotUseMemoryManagementFunctions="true"
                 canGetAndSetFMUstate="false" canSerializeFMUstate="false"
                 providesDirectionalDerivative="false"/>

  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>

  <DefaultExperiment startTime="0" stopTime="3" stepSize="1e-3"/>

  <!-- Value references as in bouncing_ball.c; indices (1-based, in this order) as in ModelStructure. -->
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="h" valueReference="0" causality="output" variability="continuous"
                    initial="calculated" description="Height of the ball">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="der(h)" valueReference="1" causality="local" variability="continuous"
                    initial="calculated">
      <Real unit="m/s" derivative="1"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="v" valueReference="2" causality="output" variability="continuous"
                    initial="calculated" description="Velocity of the ball, up positive">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="der(v)" valueReference="3" causality="local" variability="continuous"
                    initial="calculated">
      <Real unit="m/s2" derivative="3"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="g" valueReference="4" causality="parameter" variability="fixed"
                    description="Gravity">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="e" valueReference="5" causality="parameter" variability="fixed"
                    description="Coefficient of restitution">
      <Real start="0.8"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="h0_m" valueReference="6" causality="parameter" variability="fixed"
                    description="Height the ball is dropped from at rest">
      <Real unit="m" start="1"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="stop_time_s" valueReference="7" causality="parameter"
                    variability="fixed" description="A time event here ends the simulation">
      <Real unit="s" start="1e300"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="ends_at_rest" valueReference="0" causality="parameter"
                    variability="fixed"
                    description="Whether the step after the ball comes to rest ends the simulation">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="bounces" valueReference="0" causality="output" variability="discrete"
                    initial="calculated" description="How many times the ball has bounced">
      <Integer/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="step_event_period_s" valueReference="8" causality="parameter"
                    variability="fixed"
                    description="fmi2CompletedIntegratorStep asks for a step event at the first step at or after each multiple of this (0: never)">
      <Real unit="s" start="0"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="step_events" valueReference="1" causality="output" variability="discrete"
                    initial="calculated" description="How many step events the event iterations have handled">
      <Integer/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="12" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies="3"/>
      <Unknown index="4" dependencies=""/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="1" dependencies="7"/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies="5"/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="12" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
