"""The one way wavecosim compiles C: the compiler, the flags and the errors, for every C part
of the product (the FMI shell and the compiled model of the FMUs, `fmus.cbuild`; the hot loop,
`cosim.compiled_loop`; the benchmark's plain C master, `cosim.app.bench.bench_floor`).

Every C file is compiled with :data:`CFLAGS`: IEEE arithmetic in the written order (no
contraction into fused multiply-adds, no fast-math: the C ports of the core equal the Python
bit for bit) and warnings as errors, in the product build as in the tests.

Standard library only (the foundation layer).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from typing import Sequence

__all__ = ["CFLAGS", "LIBRARY_FLAGS", "BuildError", "compiler", "run"]

#: The flags of every C file: the arithmetic, the language, the warnings (as errors).
CFLAGS = ("-O2", "-ffp-contract=off", "-fno-fast-math", "-std=gnu11", "-Wall", "-Wextra",
          "-Wno-unused-parameter", "-Werror")
#: What a shared library adds (linux64).
LIBRARY_FLAGS = ("-fPIC", "-shared")


class BuildError(RuntimeError):
    """C code could not be built (no C compiler, no Python headers, a compiler error)."""


def compiler(required: str | None = None) -> str | None:
    """The C compiler: ``$CC``, else gcc, else cc. None when there is none, unless
    ``required`` says what needs one: then a BuildError naming it."""
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if cc is None and required:
        raise BuildError(f"no C compiler found (gcc, cc or $CC): {required}")
    return cc


def run(cmd: Sequence[str], what: str, hint: str = "") -> None:
    """Run one compiler command; BuildError naming ``what`` (with the compiler's messages) if
    it fails, or naming the compiler (and that it came from $CC) if it cannot be run;
    ``hint`` is appended to the latter (the way out)."""
    try:
        done = subprocess.run(list(cmd), capture_output=True, text=True)
    except OSError as exc:
        given = " (from $CC)" if cmd[0] == os.environ.get("CC") else ""
        raise BuildError(f"the C compiler {cmd[0]!r}{given} could not be run: {exc.strerror}"
                         + hint) from None
    if done.returncode != 0:
        raise BuildError(f"compiling {what} failed ({cmd[0]} exit {done.returncode}):\n"
                         f"{done.stderr.strip()}")
