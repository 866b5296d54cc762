"""``python -m wavecosim``: the ``wavecosim`` command line."""

from .cosim.app.cli import main

raise SystemExit(main())
