<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Typed3" instantiationToken="{5b1f3e0c-typed3-fmi3-test}"
    description="Test FMU with arrays and the FMI 3.0 types" generationTool="hand-written C (tests)"
    variableNamingConvention="structured">
  <CoSimulation modelIdentifier="Typed3" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUState="false" canSerializeFMUState="false"/>
  <TypeDefinitions>
    <EnumerationType name="Direction">
      <Item name="up" value="1" description="count up"/>
      <Item name="down" value="2" description="count down"/>
    </EnumerationType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="13" causality="independent" variability="continuous"/>
    <Float64 name="gain" valueReference="0" causality="parameter" variability="fixed" start="1"/>
    <Float64 name="u" valueReference="1" causality="input" start="0 0">
      <Dimension start="2"/>
    </Float64>
    <Float64 name="y" valueReference="2" causality="output">
      <Dimension start="2"/>
    </Float64>
    <Int32 name="count" valueReference="3" causality="output" variability="discrete"/>
    <Int32 name="increment" valueReference="4" causality="input" variability="discrete" start="1"/>
    <Boolean name="odd" valueReference="5" causality="output" variability="discrete"/>
    <Boolean name="enable" valueReference="6" causality="input" variability="discrete" start="true"/>
    <String name="label" valueReference="7" causality="parameter" variability="fixed">
      <Start value="typed3"/>
    </String>
    <String name="parity" valueReference="8" causality="output" variability="discrete"/>
    <Int32 name="stop_at" valueReference="9" causality="parameter" variability="fixed" start="0"/>
    <Enumeration name="mode" valueReference="10" declaredType="Direction" causality="parameter"
        variability="fixed" start="1"/>
    <Float64 name="clock" valueReference="11" causality="output"/>
    <Float64 name="K" valueReference="12" causality="parameter" variability="fixed" start="1 0 0 1">
      <Dimension start="2"/>
      <Dimension start="2"/>
    </Float64>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies="1" dependenciesKind="dependent"/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="5" dependencies=""/>
    <Output valueReference="8" dependencies=""/>
    <Output valueReference="11" dependencies=""/>
    <InitialUnknown valueReference="2" dependencies="0 1 12"/>
    <InitialUnknown valueReference="3" dependencies=""/>
    <InitialUnknown valueReference="5" dependencies=""/>
    <InitialUnknown valueReference="8" dependencies=""/>
    <InitialUnknown valueReference="11" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
