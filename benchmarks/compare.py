"""Side-by-side benchmark (see cosim/app/bench/bench.py): ``python benchmarks/compare.py [--help]``,
with wavecosim installed (``pip install -e .``).

The same as ``wavecosim bench``: this master with FMUs and in-process, libcosim and fmpy.ssp on
the exported SSP, and the raw-FMI floor, on the Section VI scenario.
"""

from wavecosim.cosim.app.bench.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
