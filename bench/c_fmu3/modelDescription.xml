<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="SpringDamper3"
  instantiationToken="{0f7d2c61-3a9e-4b58-8e21-6c4d9a0b7e53}"
  description="Mass-spring-damper driven by a force input, semi-implicit Euler steps, with variables of most FMI 3.0 types"
  generationTool="hand-written C (settle bench/c_fmu3)"
  variableNamingConvention="structured">

  <CoSimulation
    modelIdentifier="SpringDamper3"
    canHandleVariableCommunicationStepSize="true"
    canReturnEarlyAfterIntermediateUpdate="false"
    hasEventMode="false"
    providesIntermediateUpdate="false"
    canGetAndSetFMUState="false"
    canSerializeFMUState="false"
    providesDirectionalDerivatives="false"
    providesAdjointDerivatives="false"/>

  <UnitDefinitions>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>

  <TypeDefinitions>
    <EnumerationType name="Direction">
      <Item name="left" value="-1"/>
      <Item name="at_rest" value="0"/>
      <Item name="right" value="1"/>
    </EnumerationType>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors: a call that returns fmi3Error says why"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.001"/>

  <!-- Value references as in spring_damper3.c. -->
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="force" valueReference="1" causality="input" variability="continuous" start="0" unit="N"/>
    <Float64 name="x" valueReference="2" causality="output" variability="continuous" unit="m"/>
    <Float64 name="v" valueReference="3" causality="output" variability="continuous" unit="m/s"/>
    <Float32 name="state" valueReference="4" causality="output" variability="continuous"
      description="x and v, as single-precision floats"><Dimension start="2"/></Float32>
    <UInt16 name="crossings" valueReference="5" causality="output" variability="discrete"
      description="how many times x has changed sign"/>
    <Int64 name="steps" valueReference="6" causality="output" variability="discrete"
      description="doSteps taken"/>
    <Boolean name="moving_right" valueReference="7" causality="output" variability="discrete"/>
    <Enumeration name="sign" declaredType="Direction" valueReference="8" causality="output"
      variability="discrete" description="the sign of v"/>
    <String name="direction" valueReference="9" causality="output" variability="discrete"
      description="label, then right, left or at rest"/>
    <Float64 name="mass_kg" valueReference="10" causality="parameter" variability="fixed" start="1" unit="kg"/>
    <Float64 name="stiffness_n_per_m" valueReference="11" causality="parameter" variability="fixed" start="100" unit="N/m"/>
    <Float64 name="damping_ns_per_m" valueReference="12" causality="parameter" variability="fixed" start="1" unit="N.s/m"/>
    <Float64 name="x0_m" valueReference="13" causality="parameter" variability="fixed" start="0" unit="m"/>
    <Float64 name="end_time_s" valueReference="14" causality="parameter" variability="fixed" start="1e300" unit="s"/>
    <Int8 name="substeps" valueReference="15" causality="parameter" variability="fixed" start="1"/>
    <String name="label" valueReference="16" causality="parameter" variability="fixed"><Start value="spring"/></String>
    <Float64 name="force_parts" valueReference="17" causality="input" variability="continuous" start="0 0" unit="N"
      description="added to force"><Dimension start="2"/></Float64>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="2"/>
    <Output valueReference="3"/>
    <Output valueReference="4"/>
    <Output valueReference="5"/>
    <Output valueReference="6"/>
    <Output valueReference="7"/>
    <Output valueReference="8"/>
    <Output valueReference="9"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="9"/>
  </ModelStructure>
</fmiModelDescription>
