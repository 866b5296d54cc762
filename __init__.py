"""wavecosim: co-simulation of a robot driven by two control computers over a delayed link, with
the wave variables of Ott, Artigas and Preusche.

The package reads in layers, each importing only those above it in this list:

* :mod:`wavecosim.parameters`: declared parameters (name, unit, doc, default, range) and the
  two rules every layer shares (the closest valid names, whole multiples of a step);
* the core, pure mathematics with the standard library only: :mod:`wavecosim.plant` (the arm)
  and :mod:`wavecosim.controllers` (the paper's control laws);
* :mod:`wavecosim.fmus`: the core as FMI 2.0 co-simulation FMUs (blocks, the FMI shell, the
  build). Each FMU carries the parameters, the core and the shell in its resources under a
  name private to its sources;
* :mod:`wavecosim.cosim`: the generic co-simulation engine (components, connections with
  delays, systems, stepping algorithms, executions, observers, results, FMU and in-process
  components, scenario files, SSP). It imports nothing of the layers above but the parameters;
* :mod:`wavecosim.cosim.app`: the application built on all of them: the paper's scenario
  catalogue, the ``wavecosim`` command line, sweeps, the critical delay, figures and report,
  benchmarks.

``python -m wavecosim`` is the command line.
"""
