<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Faulty" guid="{b0c1f7e2-3a5d-4e69-8f12-6d7c9e0a4b33}" description="Deliberately faulty by its parameter fault: 1 segfault, 2 endless loop, 3 FMI error, 4 NaN output, 5 exit(0), 6 exit(3), 7 abort(), 8 floods stdout/stderr, 9 starts a child process (from t = 0.5 s), 10 a logged warning every step, 11 slow (2 ms a step)" generationTool="railval test FMU (hand-written C, faulty_fmi2.c)" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Faulty" canHandleVariableCommunicationStepSize="true"><SourceFiles><File name="faulty_fmi2.c"/></SourceFiles></CoSimulation>
  <UnitDefinitions><Unit name="m/s"/><Unit name="1/m"/><Unit name="N"/></UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="speed" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Real unit="m/s" start="10"/></ScalarVariable>
    <ScalarVariable name="fault" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="track.ws1.curvature" valueReference="2" causality="input" variability="continuous"><Real unit="1/m" start="0"/></ScalarVariable>
    <ScalarVariable name="track.ws2.curvature" valueReference="3" causality="input" variability="continuous"><Real unit="1/m" start="0"/></ScalarVariable>
    <ScalarVariable name="y1" valueReference="4" causality="output" variability="continuous" initial="calculated"><Real unit="N"/></ScalarVariable>
    <ScalarVariable name="y2" valueReference="5" causality="output" variability="continuous" initial="calculated"><Real unit="N"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="5"/><Unknown index="6"/></Outputs>
    <InitialUnknowns><Unknown index="5"/><Unknown index="6"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
