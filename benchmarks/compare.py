"""Side-by-side benchmark (see cosim/bench.py): ``python benchmarks/compare.py [--help]``.

The same as ``wavecosim bench``: this master with FMUs and in-process, libcosim and fmpy.ssp on
the exported SSP, and the raw-FMI floor, on the Section VI scenario.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from wavecosim.cosim.app.bench import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main())
