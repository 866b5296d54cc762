"""FMI 2.0 co-simulation wrappers (pythonfmu) over the core; arrives with the FMU issue."""
