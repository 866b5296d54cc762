"""Make ``tests.cosim.mocks`` importable under plain ``pytest`` as well as ``python -m pytest``.

``python -m pytest`` puts the working directory on sys.path; plain ``pytest``
only inserts this directory (rootdir-based "prepend" import mode).
"""

import sys
from pathlib import Path

_ROOT = str(Path(__file__).resolve().parents[2])
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)
