"""Checkpoints of a long run: ``run --checkpoint-every SECONDS`` writes ``DIR/<name>.checkpoint``,
``run --resume`` continues from it, and the results equal the uninterrupted run's bit for bit.

A checkpoint holds the execution's whole state (`cosim.execution_state.ExecutionState`) and what a
resume must match: the scenario (and, for a scenario file or an SSP package, the file's hash),
the backend, the system's parameters and the sources of every component (the FMUs' build
hash, or the package's for in-process blocks). It is written atomically (never half a file), at
the start, then every SECONDS of wall-clock time and when the run is interrupted (Ctrl-C). Once
the run has ended (complete, unstable or failed) and its results are written, it is removed: a
finished run needs no resume.

The interval is wall-clock time, not simulated time: a checkpoint bounds the work a crash
loses, which is measured in wall time, while the simulated time per wall second differs a
hundredfold between scenarios, backends and machines; and when checkpoints are taken does not
change the results.

The file is a pickle read back by an unpickler that builds nothing but plain data, NumPy arrays
and the `ExecutionState` itself.
"""

from __future__ import annotations

import hashlib
import io
import pickle
import sys
import time
from pathlib import Path

from ...errors import ConfigurationError
from ...execution import Execution
from ...execution_state import ExecutionState
from ...files import atomic_write
from ...result import FAILED, Result

__all__ = ["Checkpoints", "CheckpointError", "CHUNK_STEPS"]

#: Steps between two looks at the clock (a few tens of ms here; nothing is done per step).
CHUNK_STEPS = 500

_FORMAT = "wavecosim checkpoint 1"


class CheckpointError(ConfigurationError):
    """A checkpoint cannot be read, or is not one of this run (the message says what differs)."""


class _Unpickler(pickle.Unpickler):
    """Builds plain data, NumPy arrays and `ExecutionState`; refuses every other global."""

    def find_class(self, module: str, name: str):
        if module == ExecutionState.__module__ and name == "ExecutionState":
            return ExecutionState
        if module.split(".")[0] == "numpy" and name in ("_frombuffer", "_reconstruct", "dtype",
                                                       "ndarray", "scalar"):
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"global {module}.{name} is not allowed in a checkpoint")


def _file_hash(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def _sources(execution: Execution) -> dict[str, str]:
    """Component name -> hash of the sources it runs: an FMU's build hash (the file's own hash
    for an FMU built elsewhere), the package's for an in-process block."""
    from ....fmus.build import read_config, source_hash
    from ...fmu import FmuComponent
    out = {}
    for name, component in execution.system.components.items():
        if isinstance(component, FmuComponent):
            try:
                out[name] = read_config(component.path)["source_hash"]
            except KeyError:           # not one of wavecosim's FMUs
                out[name] = _file_hash(component.path)
        else:
            out[name] = f"{type(component).__name__} {source_hash()}"
    return out


def _first_difference(saved: dict, here: dict) -> str:
    """``"T_d = 0.006 in the checkpoint, 0.004 in this run"`` for the first differing key."""
    for key in sorted(set(saved) | set(here), key=str):
        a, b = saved.get(key, "(none)"), here.get(key, "(none)")
        if a != b:
            return f"{key} = {a!r} in the checkpoint, {b!r} in this run"
    return "nothing"


class Checkpoints:
    """The checkpoints of one run, and its loop of steps.

    Parameters
    ----------
    path : Path
        ``DIR/<name>.checkpoint``.
    execution : Execution
        The run (not yet prepared).
    scenario : str
        The name or file the run was asked for.
    backend : str
    every : float or None
        Wall-clock seconds between two checkpoints; None writes none.
    resume : bool
        Continue from the checkpoint at `path` (CheckpointError if there is none, or it is not
        one of this run).
    quiet : bool
        Print nothing.
    """

    def __init__(self, path: Path, execution: Execution, *, scenario: str, backend: str,
                 every: float | None, resume: bool, quiet: bool = False):
        self.path = Path(path)
        self.execution = execution
        self.every = every
        self.quiet = quiet
        target = Path(scenario)
        self.identity = {
            "scenario": scenario if not target.is_file() else target.name,
            "file": _file_hash(target) if target.is_file() else None,
            "backend": backend,
            "parameters": dict(execution.system.parameters),
            "sources": _sources(execution),
        }
        self.state = self._load() if resume else None
        self.ended = False      # the run ended (complete, unstable, failed): nothing to resume

    def _load(self) -> ExecutionState:
        """The state of the checkpoint, checked against this run."""
        if not self.path.is_file():
            raise CheckpointError(f"no checkpoint {self.path} to resume from (a run writes one "
                                  f"with --checkpoint-every SECONDS)")
        try:
            content = _Unpickler(io.BytesIO(self.path.read_bytes())).load()
            ok = isinstance(content, dict) and content.get("format") == _FORMAT
        except Exception as exc:
            raise CheckpointError(f"{self.path} is not a wavecosim checkpoint "
                                  f"({type(exc).__name__}: {exc})") from None
        if not ok:
            raise CheckpointError(f"{self.path} is not a wavecosim checkpoint ({_FORMAT})")
        saved = content["identity"]
        for key in ("scenario", "file", "backend"):
            if saved.get(key) != self.identity[key]:
                what = "scenario file" if key == "file" else key
                raise CheckpointError(
                    f"{self.path} is of another run: {what} {saved.get(key)!r} in the "
                    f"checkpoint, {self.identity[key]!r} in this run")
        for key, what in (("parameters", "parameter"), ("sources", "sources of component")):
            if saved.get(key) != self.identity[key]:
                raise CheckpointError(
                    f"{self.path} is of another run: {what} "
                    f"{_first_difference(saved.get(key) or {}, self.identity[key])}")
        return content["state"]

    def _write(self) -> None:
        content = {"format": _FORMAT, "identity": self.identity, "state": self.execution.save()}
        data = pickle.dumps(content, protocol=pickle.HIGHEST_PROTOCOL)
        atomic_write(self.path, lambda f: f.write(data), binary=True)

    def _say(self, text: str) -> None:
        if not self.quiet:
            print(text, file=sys.stderr)

    def run(self) -> Result:
        """Prepare (and restore), step to the end with checkpoints, finish.

        Raises
        ------
        KeyboardInterrupt
            As `Execution.run` (with ``.result``), after writing a checkpoint of where the
            run stopped.
        """
        execution = self.execution
        execution.prepare()
        try:
            if self.state is not None:
                execution.restore(self.state)
                system = execution.system
                self._say(f"resumed from {self.path} at t = "
                          f"{system.start + execution.step_index * system.step:.6g} s (step "
                          f"{execution.step_index} of {execution.n_steps})")
            if self.every is not None:
                self._write()      # at once: also proves that every component can save
            last = time.monotonic()
            status = execution.advance(CHUNK_STEPS)
            while status is None:
                if self.every is not None and time.monotonic() - last >= self.every:
                    self._write()
                    last = time.monotonic()
                status = execution.advance(CHUNK_STEPS)
            self.ended = not (status == FAILED and execution.at_step_boundary)
            if not self.ended and self.every is not None:     # interrupted between two steps
                self._write()      # said even when quiet, as the interruption itself is
                print(f"wavecosim: checkpoint at step {execution.step_index} written to "
                      f"{self.path}: continue with --resume", file=sys.stderr)
        except BaseException:
            try:
                execution.finish()
            except KeyboardInterrupt:
                pass               # the exception in flight is the one to report
            raise
        return execution.finish()

    def discard(self) -> None:
        """Remove the checkpoint once the run has ended and its results are written (a
        finished run needs no resume); an interrupted run keeps it."""
        if self.ended:
            self.path.unlink(missing_ok=True)
