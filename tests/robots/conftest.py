"""Make ``tests.robots.spec11`` (the independent Pinocchio oracle) importable under plain
``pytest`` as well as ``python -m pytest`` (as ``tests/cosim/conftest.py`` does for its mocks)."""

import sys
from pathlib import Path

_ROOT = str(Path(__file__).resolve().parents[2])
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)
