"""The co-simulation engine: generic, it knows nothing of the robot or the paper.

Roles, each in the file of its name: `component` (the interface every component offers),
`connection` (an output to an input, with a delay in whole steps), `system` (components,
connections, step, stepping order), `latency` (which producer sample each connection
delivers under each scheme), `algorithm` (the fixed-step Gauss-Seidel and Jacobi stepping) with
its `delay_line`, `execution` (one run, in parts, its whole state saved and restored: `execution_state`),
`signal_plan` (the slots derived signals and observers read), `linearize` (the macro step
linearized about a rest state: spectrum, growing modes), `observers` (recording, energy monitor,
divergence stop), `result` (the time series and its files), `fmu` (a component that is an FMU:
with `fmu_description`, which reads its model description, the only modules that talk to fmpy;
`pythonfmu_release` works around pythonfmu's binaries at exit), `inprocess` (a component that
wraps an in-process block), `scenario_file` (systems written in TOML), `ssd`, `ssp` and
`ssp_write` (SSP 1.0 packages: shared XML, reading, writing), `files` (atomic writes),
`archive` (safe extraction), `errors`.

The application built on it, the paper's system, is `wavecosim.cosim.app`; the engine imports
nothing of it, nor of `wavecosim.plant`, `wavecosim.controllers` or `wavecosim.fmus`
(`tests/test_layers.py` checks).
"""
