<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Staircase" guid="{5d1a7c2e-3f4b-4e8a-9c61-2b7d0e9f4a13}" description="railval test model (fixed communication step): counters stepped by time events (n) and state events (m), a discrete input u integrated by w" generationTool="railval test FMU (hand-written C)" variableNamingConvention="structured" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="Staircase"><SourceFiles><File name="model.c"/><File name="railval_core.c"/><File name="fmi2_wrapper.c"/></SourceFiles></ModelExchange>
  <CoSimulation modelIdentifier="Staircase" canHandleVariableCommunicationStepSize="false"><SourceFiles><File name="model.c"/><File name="railval_core.c"/><File name="fmi2_wrapper.c"/></SourceFiles></CoSimulation>
  <UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="8.5" stepSize="0.25"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="1" causality="local" variability="continuous" initial="calculated"><Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="2" causality="output" variability="discrete" initial="exact" description="time events so far: floor(t / period)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="m" valueReference="3" causality="output" variability="discrete" initial="exact" description="state events so far: levels level0 + k crossed by x = t"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="period" valueReference="4" causality="parameter" variability="fixed" initial="exact"><Real unit="s" start="1"/></ScalarVariable>
    <ScalarVariable name="level0" valueReference="5" causality="parameter" variability="fixed" initial="exact"><Real start="0.6"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="6" causality="input" variability="discrete"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="w" valueReference="7" causality="output" variability="continuous" initial="exact" description="integral of u"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="der(w)" valueReference="9" causality="local" variability="continuous" initial="calculated"><Real derivative="8"/></ScalarVariable>
    <ScalarVariable name="u_seen" valueReference="10" causality="output" variability="discrete" initial="calculated" description="the value of u the model holds"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="3"/><Unknown index="4"/><Unknown index="8"/><Unknown index="10"/></Outputs>
    <Derivatives><Unknown index="2"/><Unknown index="9"/></Derivatives>
    <InitialUnknowns><Unknown index="2"/><Unknown index="9"/><Unknown index="10"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
