"""Studies over many runs: sweeps on a grid (`sweep`, `grid`) and where they run (`executors`),
their maps, the linearized stability (`stability`, `linear_scan`) and the critical delay."""
