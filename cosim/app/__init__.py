"""The application: the paper's system built on the engine.

`scenarios` (the catalogue of the paper's scenarios and their wiring), `cli` (the ``wavecosim``
command line) and its commands, sweeps and the critical-delay search, `report` (figures,
metrics, report.html), `bench` (the benchmark), `progress` (progress lines), `checkpoints`
(a long run's checkpoints, and its resume).
"""
