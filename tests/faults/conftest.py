"""Fixtures of the fault-injection tests: the faulty C FMU, built once per session (the private
temporary folder their counts of ``wavecosim_fmu_*`` folders use, ``private_tmp``, is in
tests/conftest.py)."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

_ROOT = str(Path(__file__).resolve().parents[2])
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)

HERE = Path(__file__).resolve().parent
MODEL_IDENTIFIER = "faulty"
GUID = "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"  # the same literal as in faulty_fmu.c

MODEL_DESCRIPTION = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="faulty"
  guid="{GUID}"
  description="y = u + number of completed steps; fails or turns NaN on demand"
  generationTool="wavecosim tests/faults"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="{MODEL_IDENTIFIER}"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>
  <DefaultExperiment startTime="0" stopTime="0.1" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="u" valueReference="0" causality="input" variability="continuous">
      <Real start="0.5"/>
    </ScalarVariable>
    <!-- 2 --><ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 3 --><ScalarVariable name="fail_at" valueReference="2" causality="parameter" variability="fixed" initial="exact"
      description="step index k at which fmi2DoStep fails (-1: never)">
      <Integer start="-1"/>
    </ScalarVariable>
    <!-- 4 --><ScalarVariable name="nan_at" valueReference="3" causality="parameter" variability="fixed" initial="exact"
      description="from step index k on, y = NaN (-1: never)">
      <Integer start="-1"/>
    </ScalarVariable>
    <!-- 5 --><ScalarVariable name="mode" valueReference="4" causality="parameter" variability="fixed" initial="exact"
      description="0: fmi2DoStep returns fmi2Error, 1: fmi2Discard, 2: fmi2Terminate fails, 3: fmi2ExitInitializationMode fails">
      <Integer start="0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def build_faulty_fmu(folder: Path) -> Path:
    """Compile faulty_fmu.c and zip it with its model description into ``folder/faulty.fmu``."""
    gcc = shutil.which("gcc")
    if gcc is None:   # the FMUs' own binary needs it too: a missing gcc fails, never skips
        pytest.fail("gcc is needed to build the faulty C FMU (and the project's FMUs)")
    so = folder / f"{MODEL_IDENTIFIER}.so"
    native = HERE.parents[1] / "fmus" / "shell"
    subprocess.run([gcc, "-shared", "-fPIC", "-O2", "-Wall", "-Werror", f"-I{native}", "-o",
                    str(so), str(HERE / "faulty_fmu.c"), "-lm"], check=True, capture_output=True,
                   text=True)
    fmu = folder / "faulty.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", MODEL_DESCRIPTION)
        zf.write(so, f"binaries/linux64/{MODEL_IDENTIFIER}.so")
    so.unlink()
    return fmu


@pytest.fixture(scope="session")
def faulty_fmu(tmp_path_factory) -> Path:
    """The faulty FMU (see faulty_fmu.c), built once per session."""
    return build_faulty_fmu(tmp_path_factory.mktemp("faulty_fmu"))
