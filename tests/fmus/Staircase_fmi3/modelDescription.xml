<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Staircase" instantiationToken="{5d1a7c2e-3f4b-4e8a-9c61-2b7d0e9f4a13}" description="railval test model: counters stepped by time events (n) and state events (m), a discrete input u integrated by w" generationTool="railval test FMU (hand-written C)" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="Staircase"/>
  <CoSimulation modelIdentifier="Staircase" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="8.5" stepSize="0.25"/>
  <ModelVariables>
    <Float64 name="time" valueReference="8" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="x" valueReference="0" causality="output" variability="continuous" initial="exact" start="0"/>
    <Float64 name="der(x)" valueReference="1" causality="local" variability="continuous" initial="calculated" derivative="0"/>
    <Float64 name="n" valueReference="2" causality="output" variability="discrete" initial="exact" start="0" description="time events so far: floor(t / period)"/>
    <Float64 name="m" valueReference="3" causality="output" variability="discrete" initial="exact" start="0" description="state events so far: levels level0 + k crossed by x = t"/>
    <Float64 name="period" valueReference="4" causality="parameter" variability="fixed" initial="exact" unit="s" start="1"/>
    <Float64 name="level0" valueReference="5" causality="parameter" variability="fixed" initial="exact" start="0.6"/>
    <Float64 name="u" valueReference="6" causality="input" variability="discrete" start="0"/>
    <Float64 name="w" valueReference="7" causality="output" variability="continuous" initial="exact" start="0" description="integral of u"/>
    <Float64 name="der(w)" valueReference="9" causality="local" variability="continuous" initial="calculated" derivative="7"/>
    <Float64 name="u_seen" valueReference="10" causality="output" variability="discrete" initial="calculated" description="the value of u the model holds"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="2"/>
    <Output valueReference="3"/>
    <Output valueReference="7"/>
    <Output valueReference="10"/>
    <ContinuousStateDerivative valueReference="1"/>
    <ContinuousStateDerivative valueReference="9"/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="10"/>
    <EventIndicator valueReference="0"/>
  </ModelStructure>
</fmiModelDescription>
