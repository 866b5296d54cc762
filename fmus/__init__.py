"""The core as FMI 2.0 co-simulation FMUs.

* `fmus.blocks`: the one mapping of the core (`plant`, `controllers`) to named scalar inputs,
  outputs and parameters, used by the FMUs and the engine's in-process components alike;
* `fmus.signals`: the signals' names, units and meanings;
* `fmus.shell`: the FMI shell written once for every block (pythonfmu variables, stepping,
  state, errors), called by the FMU's binary (`fmus/native/fmi2shell.c` on linux64);
* `fmus.build`: builds the FMUs, each carrying the parameters, the core, the blocks and the
  shell in its resources under a package name private to its sources.

``blocks``, ``signals`` and ``shell`` travel inside every FMU: they import only the standard
library, `wavecosim.parameters`, the core and (the shell) pythonfmu.
"""
