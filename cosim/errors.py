"""Exception classes of the co-simulation master.

Each class subclasses the builtin a caller would naturally catch (``ValueError``
for a bad description, ``RuntimeError`` for a failure during a run), and every
message names the offender: which component, variable, connection, key or file,
and what was expected and found.
"""

from __future__ import annotations

from collections.abc import Iterable

from ..parameters import closest as _closest_names

__all__ = [
    "CosimError",
    "ConfigurationError",
    "WiringError",
    "ComponentError",
    "StateError",
    "ScenarioFileError",
    "PerSampleLoopNote",
    "closest_hint",
]


def closest_hint(name: str, candidates: Iterable[str], n: int = 3) -> str:
    """Return a message fragment offering the candidates closest to `name`.

    Which candidates are close is the rule of `wavecosim.parameters.closest`, the one
    rule of the project.

    Parameters
    ----------
    name : str
        The unknown name.
    candidates : iterable of str
        The valid names.
    n : int
        Maximum number of suggestions.

    Returns
    -------
    str
        ``"; closest: a, b"`` or, when nothing is close, ``"; valid: ..."``
        listing up to ten valid names (``"; there are none"`` if there are none).
    """
    candidates = list(candidates)
    if not candidates:
        return "; there are none"
    near = _closest_names(name, candidates, n)
    if near:
        return "; closest: " + ", ".join(near)
    shown = ", ".join(candidates[:10])
    more = f", ... ({len(candidates)} in all)" if len(candidates) > 10 else ""
    return f"; valid: {shown}{more}"


class CosimError(Exception):
    """Base class of all errors raised by the co-simulation master."""


class ConfigurationError(CosimError, ValueError):
    """The system description is invalid (step, stop, delay, algorithm, type...)."""


class WiringError(ConfigurationError):
    """A connection, or the lack of one, is invalid.

    Parameters
    ----------
    message : str
        What is wrong, naming the connection or variable.
    connection : Connection or None
        The offending connection, when there is one (lets a file loader point
        to the entry that declared it).
    """

    def __init__(self, message: str, connection: object | None = None):
        super().__init__(message)
        self.connection = connection


class ComponentError(CosimError, RuntimeError):
    """A component raised while it was being set up, stepped or read.

    Parameters
    ----------
    component : str
        Name of the component.
    time : float
        Simulation time t_k of the step (or set-up) that failed, in s.
    message : str
        The original error text.

    Attributes
    ----------
    result : Result or None
        The partial result of the run, attached by `Execution.run` when it
        re-raises.
    """

    def __init__(self, component: str, time: float, message: str):
        self.component = component
        self.time = time
        self.message = message
        self.result = None
        super().__init__(f"component {component!r} failed at t={time:.10g} s: {message}")


class StateError(CosimError, RuntimeError):
    """A state cannot be saved, restored or read as a vector: a component that cannot save its
    state (an FMU whose model description says so), a serialized state that is not JSON, a
    vector of the wrong length, or a state saved from another system. The message names the
    component (or the execution) and what was expected and found."""


class ScenarioFileError(ConfigurationError):
    """A scenario file cannot be read or describes an invalid system.

    Parameters
    ----------
    path : str
        The file.
    key : str or None
        Key path of the offending entry, e.g. ``"connections[2].delay"``.
    message : str
        What is wrong.
    line : int or None
        Line number (1-based), when the TOML parser gives it.
    """

    def __init__(self, path: str, key: str | None, message: str, line: int | None = None):
        self.path = str(path)
        self.key = key
        self.line = line
        self.reason = message
        where = self.path
        if line is not None and f"line {line}" not in message:
            where += f", line {line}"
        if key:
            where += f": {key}"
        super().__init__(f"{where}: {message}")


class PerSampleLoopNote(UserWarning):
    """A run that could take its steps in the compiled loop takes them one by one, in the
    per-sample loop, because of something in the system (a component that is not an FMU or
    cannot save its state, an observer or derived signal written per sample...) or of the
    machine (no C compiler): the same results, slower. Issued once per run, naming the
    offender and why; the command line prints it as ``wavecosim: note: ...`` (`label`)."""

    label = "note"


def unsaid(context: str, message: str) -> str:
    """``message`` without a beginning that says ``context`` again ("component 'f': ...")."""
    return message[len(context) + 2:] if context and message.startswith(context + ": ") \
        else message


def said_once(context: str, message: str) -> str:
    """``context: message`` with what both say said once: a message that begins with the
    last part of ``context`` (e.g. "component 'f': ...", after "pkg.ssp: component 'f'") loses
    that beginning."""
    return f"{context}: {unsaid(context.rsplit(': ', 1)[-1], message)}"
