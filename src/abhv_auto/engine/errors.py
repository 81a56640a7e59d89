"""Exception hierarchy of abhv_auto.

Every error names its cause: the constant and line for constants files, the
file and line for malformed output files, the label for restarts and the
status code for the kernel.
"""
from __future__ import annotations

from typing import Optional


class AbhvAutoError(Exception):
    """Base class of all abhv_auto errors."""


def _where(path: Optional[str], line: Optional[int]) -> str:
    """' on line 3 of c.ab' / ' on line 3' / ' in c.ab' / ''."""
    text = ""
    if line is not None:
        text += f" on line {line}"
    if path is not None:
        text += f" of {path}" if line is not None else f" in {path}"
    return text


class ConstantsError(AbhvAutoError):
    """A bad AUTO constants file or value.

    Attributes: ``key`` (the constant, or None), ``line`` (1-based line number
    in the file, or None), ``path`` (file name, or None), ``reason`` (the bare
    message without the location).
    """

    def __init__(self, reason: str, *, key: Optional[str] = None,
                 line: Optional[int] = None, path: Optional[str] = None):
        self.reason = reason
        self.key = key
        self.line = line
        self.path = None if path is None else str(path)
        super().__init__(reason + _where(self.path, line))


class MissingFileError(AbhvAutoError, FileNotFoundError):
    """A constants or equations file that does not exist: a project error (one line from
    the CLI) that is also the FileNotFoundError a caller may already catch."""


class ArgumentError(AbhvAutoError, ValueError):
    """A run() argument of the wrong type or value (timeout=, writer=, progress=): a project
    error (one line) that is also the ValueError a caller may already catch."""


class RestartError(AbhvAutoError):
    """A restart label or record that cannot be found or used."""


class KernelError(AbhvAutoError):
    """The C kernel returned a failure status.

    Attributes: ``status`` (the abk_status integer) and ``message`` (the
    kernel's own explanation).
    """

    def __init__(self, status: int, message: str):
        self.status = int(status)
        self.message = message
        super().__init__(f"kernel error {self.status}: {message}")


class FormatWarning(UserWarning):
    """A b./s. file whose last row or record was cut (an interrupted write) was read
    without it."""


class BuildError(AbhvAutoError):
    """Compiling or loading a model library failed."""


class FormatError(AbhvAutoError):
    """A malformed b., s. or d. file.

    Attributes: ``path``, ``line`` (1-based, or None) and ``reason``.
    """

    def __init__(self, reason: str, *, path: Optional[str] = None,
                 line: Optional[int] = None):
        self.reason = reason
        self.path = None if path is None else str(path)
        self.line = line
        loc = ""
        if self.path is not None:
            loc = self.path + (f", line {line}" if line is not None else "") + ": "
        elif line is not None:
            loc = f"line {line}: "
        super().__init__(loc + reason)


class UserCodeCrash(AbhvAutoError):
    """The isolated child running the kernel and the user's routines died.

    Attributes: ``signal`` (the signal number, or None), ``signal_name``
    ('SIGSEGV', ...), ``exitcode`` (the exit status when the child called
    exit(), else None), ``routine`` ('func', 'stpnt', 'pvls', 'the kernel' or
    None when unknown), ``last_point`` (the last accepted Point, or None),
    ``files`` (b./s./d. paths holding every point computed before the crash)
    and ``result`` (the partial Result).
    """

    def __init__(self, message: str, *, signal=None, signal_name=None, exitcode=None,
                 routine=None, last_point=None, files=None, result=None):
        self.signal, self.signal_name, self.exitcode = signal, signal_name, exitcode
        self.routine, self.last_point = routine, last_point
        self.files = dict(files or {})
        self.result = result
        super().__init__(message)


class RunTimeout(AbhvAutoError):
    """An isolated run did not finish within its `timeout`; the child was killed.
    ``result`` holds the points received before, ``files`` where they are."""

    def __init__(self, message: str, *, files=None, result=None, routine=None):
        self.files, self.result, self.routine = dict(files or {}), result, routine
        super().__init__(message)


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) or SIGTERM stopped a run.  A KeyboardInterrupt, so code
    that does not expect it stops as on any Ctrl-C; ``result`` is the partial
    Result (its files complete up to the last accepted point), ``signal_name``
    the signal that stopped it."""

    def __init__(self, message: str, *, result=None, signal_name: str = "SIGINT"):
        self.result, self.signal_name = result, signal_name
        super().__init__(message)


class OutputError(AbhvAutoError):
    """The output directory cannot be used (not a directory, cannot be created or
    written, a name too long)."""


class OutputBusy(AbhvAutoError):
    """Another live run is writing the same b./s./d. files (an output-directory lock)."""
