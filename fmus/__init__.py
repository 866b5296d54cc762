"""The core as FMI 2.0 co-simulation FMUs.

* `fmus.blocks`: the one mapping of the core (`plant`, `controllers`) to named scalar inputs,
  outputs and parameters, used by the FMUs and the engine's in-process components alike;
* `fmus.signals`: the signals' names, units and meanings;
* `fmus.python_fmu`: the Python side of an FMU, written once for every block: the variables
  pythonfmu writes into the model description (`BlockShell`), and the block the C shell's
  Python block calls (`CoreBlock`);
* `fmus/shell/` (C): the one FMI shell of both flavours (state machine, checks, logging, FMU
  state) and the Python block with the embedding; `fmus/compiled/` (C): the compiled
  flavour's blocks over the C ports of `plant` and `controllers`;
* `fmus.cbuild`: compiles every C part with one set of flags and generates each FMU's tables;
* `fmus.build`: builds the FMUs, each carrying the parameters, the core, the blocks and the
  Python side in its resources (Python flavour) under a package name private to its sources.

``blocks``, ``signals`` and ``python_fmu`` travel inside every Python FMU: they import only the
standard library, `wavecosim.parameters`, the core and (python_fmu) pythonfmu.
"""
