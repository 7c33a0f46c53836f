<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="QuirkTypes" guid="{5e1f3c2a-7d4b-4c9e-9a61-2b8f0d3e4c71}" description="Integer, Enumeration, Boolean and String outputs" generationTool="railval test FMU (hand-written C, quirk_fmi2.c)" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="QuirkTypes"><SourceFiles><File name="quirk_fmi2.c"/></SourceFiles></ModelExchange>
  <CoSimulation modelIdentifier="QuirkTypes" canHandleVariableCommunicationStepSize="true"><SourceFiles><File name="quirk_fmi2.c"/></SourceFiles></CoSimulation>
  <TypeDefinitions>
    <SimpleType name="Mode"><Enumeration><Item name="early" value="1"/><Item name="middle" value="2"/><Item name="late" value="3"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="ud" valueReference="1" causality="input" variability="discrete"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="2" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="3" causality="local" variability="continuous" initial="calculated"><Real derivative="3"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="4" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="n" valueReference="0" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="1" causality="output" variability="discrete" initial="calculated"><Enumeration declaredType="Mode"/></ScalarVariable>
    <ScalarVariable name="late" valueReference="0" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="label" valueReference="0" causality="output" variability="discrete" initial="calculated"><String/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="3"/><Unknown index="5"/><Unknown index="6"/><Unknown index="7"/><Unknown index="8"/><Unknown index="9"/></Outputs>
    <Derivatives><Unknown index="4"/></Derivatives>
    <InitialUnknowns><Unknown index="4"/><Unknown index="5"/><Unknown index="6"/><Unknown index="7"/><Unknown index="8"/><Unknown index="9"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
