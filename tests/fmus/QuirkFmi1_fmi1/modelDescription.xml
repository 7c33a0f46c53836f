<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="QuirkFmi1" modelIdentifier="QuirkFmi1"
  guid="{9b1d2c3e-4f5a-4b6c-8d7e-0f1a2b3c4d5e}"
  description="FMI 1.0 Co-Simulation: x' = 1 + u, y = 2 u"
  generationTool="railval test FMU (hand-written C, quirk_fmi1.c)"
  numberOfContinuousStates="0" numberOfEventIndicators="0">
  <DefaultExperiment startTime="0" stopTime="1" tolerance="1e-6"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <Implementation>
    <CoSimulation_StandAlone>
      <Capabilities canHandleVariableCommunicationStepSize="true" canHandleEvents="true"/>
    </CoSimulation_StandAlone>
  </Implementation>
</fmiModelDescription>
