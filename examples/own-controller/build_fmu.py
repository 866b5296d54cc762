#!/usr/bin/env python3
"""Build pd_controller.fmu, an FMI 2.0 co-simulation FMU of the joint PD controller in
pd_controller.c (see README.md next to this file).

    python build_fmu.py [--out DIR]

writes DIR/pd_controller.fmu (DIR: this script's folder unless given) and prints its path.
Needs only Python's standard library and a C compiler: $CC, else cc, else gcc from PATH. Builds
the binary for this machine (binaries/linux64 on Linux, binaries/darwin64 on macOS).
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "pd_controller.c"
MODEL_IDENTIFIER = "pd_controller"
GUID = "{0f6c1d2e-3a4b-4c5d-8e9f-a0b1c2d3e4f5}"  # the same literal as in pd_controller.c

MODEL_DESCRIPTION = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="pd_controller"
  guid="{GUID}"
  description="Joint PD controller (one joint), sampled: tau is computed at each communication point from the inputs then and held over the step"
  author="the user"
  version="1.0"
  generationTool="examples/own-controller/build_fmu.py"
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
  <UnitDefinitions>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/><DisplayUnit name="deg/s" factor="57.29577951308232"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m/rad"><BaseUnit kg="1" m="2" s="-2" rad="-1"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors: refused values, non-finite inputs"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="K" valueReference="0" causality="parameter" variability="tunable" initial="exact"
      description="stiffness: torque per rad of position error">
      <Real unit="N.m/rad" min="0" start="1000"/>
    </ScalarVariable>
    <!-- 2 --><ScalarVariable name="B" valueReference="1" causality="parameter" variability="tunable" initial="exact"
      description="damping: torque per rad/s of velocity error">
      <Real unit="N.m.s/rad" min="0" start="40"/>
    </ScalarVariable>
    <!-- 3 --><ScalarVariable name="mode" valueReference="2" causality="parameter" variability="tunable" initial="exact"
      description="0: off (tau = 0), 1: PD, 2: P only">
      <Integer min="0" max="2" start="1"/>
    </ScalarVariable>
    <!-- 4 --><ScalarVariable name="limit" valueReference="3" causality="parameter" variability="tunable" initial="exact"
      description="saturate |tau| at tau_max">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- 5 --><ScalarVariable name="tau_max" valueReference="4" causality="parameter" variability="tunable" initial="exact"
      description="torque limit (when limit is true)">
      <Real unit="N.m" min="0" start="100"/>
    </ScalarVariable>
    <!-- 6 --><ScalarVariable name="q" valueReference="5" causality="input" variability="continuous"
      description="measured joint position">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <!-- 7 --><ScalarVariable name="qd" valueReference="6" causality="input" variability="continuous"
      description="measured joint velocity">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <!-- 8 --><ScalarVariable name="q_ref" valueReference="7" causality="input" variability="continuous"
      description="reference joint position">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <!-- 9 --><ScalarVariable name="qd_ref" valueReference="8" causality="input" variability="continuous"
      description="reference joint velocity">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <!-- 10 --><ScalarVariable name="tau" valueReference="9" causality="output" variability="discrete" initial="calculated"
      description="joint torque: K (q_ref - q) + B (qd_ref - qd) (mode 1), K (q_ref - q) (mode 2), 0 (mode 0), clipped to [-tau_max, tau_max] when limit; from the inputs at the start of the step, held over it">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 11 --><ScalarVariable name="saturated" valueReference="10" causality="output" variability="discrete" initial="calculated"
      description="tau was clipped at the last update">
      <Boolean/>
    </ScalarVariable>
    <!-- 12 --><ScalarVariable name="n_saturated" valueReference="11" causality="output" variability="discrete" initial="calculated"
      description="number of steps whose tau was clipped">
      <Integer/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="10" dependencies="1 2 3 4 5 6 7 8 9"/>
      <Unknown index="11" dependencies="1 2 3 4 5 6 7 8 9"/>
      <Unknown index="12" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def binary_folder() -> tuple[str, str]:
    """The FMI 2.0 binaries folder and library extension of this machine."""
    machine = platform.machine().lower()
    bits64 = sys.maxsize > 2**32 and machine not in ("i386", "i686", "x86")
    if sys.platform.startswith("linux"):
        return ("linux64" if bits64 else "linux32"), ".so"
    if sys.platform == "darwin":
        return "darwin64", ".dylib"
    raise SystemExit(f"build_fmu.py builds with cc/gcc on Linux and macOS, not {sys.platform}:"
                     f" compile pd_controller.c into binaries/win64/{MODEL_IDENTIFIER}.dll"
                     f" by hand")


def find_compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise SystemExit("no C compiler: set $CC or put cc or gcc on PATH")
    return cc


def build(out_dir: Path) -> Path:
    """Compile pd_controller.c and zip it with its model description into
    out_dir/pd_controller.fmu (written whole: never a half-written FMU under that name)."""
    folder, extension = binary_folder()
    cc = find_compiler()
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{MODEL_IDENTIFIER}.fmu"
    with tempfile.TemporaryDirectory(prefix="pd_controller_") as tmp:
        library = Path(tmp) / f"{MODEL_IDENTIFIER}{extension}"
        cmd = [cc, "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-o", str(library),
               str(SOURCE), "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"compiling {SOURCE.name} failed ({' '.join(cmd)}):\n"
                             f"{done.stderr.strip()}")
        partial = out_dir / f".{target.name}.partial"
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", MODEL_DESCRIPTION)
            zf.write(library, f"binaries/{folder}/{MODEL_IDENTIFIER}{extension}")
        os.replace(partial, target)
    return target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=HERE,
                        help="folder to write pd_controller.fmu into (default: %(default)s)")
    args = parser.parse_args(argv)
    print(build(args.out.resolve()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
