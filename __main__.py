"""``python -m wavecosim``: the ``wavecosim`` command line."""

from .cosim.app.cli.cli import main

if __name__ == "__main__":     # not when a spawned worker process imports it
    raise SystemExit(main())
