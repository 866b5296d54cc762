"""The application: the paper's system built on the engine, in five groups by job.

`cli` (the ``wavecosim`` command line: the parser, the sub-commands, their options, progress
bars and checkpoints), `system` (the scenarios and their wiring, contact, networks, the SSP
export), `studies` (sweeps, grids, executors, maps, stability, critical delays), `report` (the
figures, the HTML report, the animated arm) and `bench` (the benchmark).
"""
