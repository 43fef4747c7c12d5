<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="SpringDamperC"
  guid="{5b3c2f0e-8d7a-4e61-9c2b-1f4a6d8e0c37}"
  description="Mass-spring-damper driven by a force input, one semi-implicit Euler step per doStep"
  generationTool="hand-written C (settle bench/c_fmu)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="SpringDamperC"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false"/>

  <UnitDefinitions>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors: a call that returns fmi2Error says why"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.001"/>

  <!-- Value references as in spring_damper.c; indices (1-based, in this order) as in ModelStructure. -->
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="force" valueReference="0" causality="input" variability="continuous"
                    description="Force on the mass">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous"
                    initial="calculated" description="Position of the mass">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="v" valueReference="2" causality="output" variability="continuous"
                    initial="calculated" description="Velocity of the mass">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="mass_kg" valueReference="3" causality="parameter" variability="fixed"
                    initial="exact" description="Mass (must be positive)">
      <Real unit="kg" start="1"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="stiffness_n_per_m" valueReference="4" causality="parameter"
                    variability="fixed" initial="exact" description="Spring stiffness">
      <Real unit="N/m" min="0" start="100"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="damping_ns_per_m" valueReference="5" causality="parameter"
                    variability="fixed" initial="exact" description="Damping coefficient">
      <Real unit="N.s/m" min="0" start="2"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="x0_m" valueReference="6" causality="parameter" variability="fixed"
                    initial="exact" description="Initial position (the mass starts at rest)">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="end_time_s" valueReference="7" causality="parameter" variability="fixed"
                    initial="exact" description="When the FMU ends the simulation (fmi2Discard)">
      <Real unit="s" min="0" start="1e300"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="ends_simulation" valueReference="0" causality="parameter"
                    variability="fixed" initial="exact"
                    description="Whether the discard at end_time_s says fmi2Terminated">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="crossings" valueReference="0" causality="output" variability="discrete"
                    initial="calculated" description="How many times x has changed sign">
      <Integer/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="moving_right" valueReference="1" causality="output"
                    variability="discrete" initial="calculated" description="Whether v > 0">
      <Boolean/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="direction" valueReference="0" causality="output"
                    variability="discrete" initial="calculated"
                    description="The sign of v: right, left or at rest">
      <String/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <!-- No direct feedthrough: the outputs after a step do not depend on the input set for the next. -->
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="7"/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
