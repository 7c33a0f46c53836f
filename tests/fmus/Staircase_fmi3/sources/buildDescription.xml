<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="Staircase">
    <SourceFileSet language="C99">
      <SourceFile name="model.c"/>
      <SourceFile name="railval_core.c"/>
      <SourceFile name="fmi3_wrapper.c"/>
    </SourceFileSet>
  </BuildConfiguration>
</fmiBuildDescription>
