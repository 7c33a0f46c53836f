<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="QuirkArray" instantiationToken="{c0a3f1e2-4b5d-4e6f-8a7b-9c0d1e2f3a4b}" description="an FMI 3 array output y[3] = (i + 1) t + u, and Int32, Float32, Boolean outputs" generationTool="railval test FMU (hand-written C, quirk_fmi3.c)">
  <CoSimulation modelIdentifier="QuirkArray" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="u" valueReference="1" causality="input" variability="continuous" start="0"/>
    <Float64 name="y" valueReference="2" causality="output" variability="continuous"><Dimension start="3"/></Float64>
    <Float64 name="total" valueReference="3" causality="output" variability="continuous"/>
    <Int32 name="count" valueReference="4" causality="output" variability="discrete"/>
    <Float32 name="half" valueReference="5" causality="output" variability="continuous"/>
    <Boolean name="late" valueReference="6" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2"/>
    <Output valueReference="3"/>
    <Output valueReference="4"/>
    <Output valueReference="5"/>
    <Output valueReference="6"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
  </ModelStructure>
</fmiModelDescription>
