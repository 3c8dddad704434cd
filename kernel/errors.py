"""The exceptions mascot raises, in one place.

Every error a user can cause by what they wrote is a :class:`DesignError`; it carries
the key path of the offending value (``controller.C[2]``: items of a list are counted
from 1, like agents and subsystems in the paper) so the CLI can print one line that
names it. An invalid option of a command or argument of a library function (a
backend, a solver, an output path: things that are not in the design file) is a
:class:`UsageError` naming the option. Failures of a numerical backend are
:class:`SolverError`; of an external program mascot runs (the C compiler, make, the
cross toolchain, QEMU), :class:`ToolError`, of which a failed build is a
:class:`BuildError`.

The command line maps them to exit codes: DesignError and UsageError 2, SolverError 3,
ToolError (BuildError) 5, ContradictionError (a run against a certificate: a defect) 4.
"""

from __future__ import annotations

__all__ = ["MascotError", "DesignError", "UsageError", "SolverError", "ToolError", "BuildError", "ContradictionError",
           "MascotWarning"]


class MascotError(Exception):
    """Base class of every exception mascot raises on purpose."""


class DesignError(MascotError, ValueError):
    """A design file (or a value derived from it) is invalid.

    Parameters
    ----------
    message : str
        What was expected and what was found, in one line.
    key : str, optional
        Key path of the offending value, e.g. ``"graph.adjacency"`` or
        ``"agents[3].initial_state"``. Items are counted from 1.
    source : str, optional
        The file the value came from, when there is one.
    """

    def __init__(self, message: str, key: str | None = None, source: str | None = None):
        self.message = " ".join(str(message).split())
        self.key = key
        self.source = source
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = ""
        if self.source:
            where += f"{self.source}: "
        if self.key:
            where += f"{self.key}: "
        return where + self.message

    def with_source(self, source: str) -> "DesignError":
        """Return the same error attributed to the file ``source``."""
        return DesignError(self.message, key=self.key, source=source)

    def within(self, prefix: str) -> "DesignError":
        """Return the same error with its key path placed under ``prefix``."""
        key = prefix if not self.key else (f"{prefix}.{self.key}" if not self.key.startswith("[") else prefix + self.key)
        return DesignError(self.message, key=key, source=self.source)


class SolverError(MascotError, RuntimeError):
    """A numerical solver failed (as opposed to answering "infeasible")."""


class UsageError(MascotError, ValueError):
    """An option of a command, or the matching argument of a library function, is invalid.

    Parameters
    ----------
    message : str
        What was expected and what was found, in one line.
    option : str
        The option as the command line spells it (``"--solver"``, ``"-o"``); library
        functions whose arguments are options use the same spelling, so that the
        message names what the user typed.
    """

    def __init__(self, message: str, option: str):
        self.message = " ".join(str(message).split())
        self.option = option
        super().__init__(self.__str__())

    def __str__(self) -> str:
        return f"{self.option}: {self.message}"


class ToolError(MascotError, RuntimeError):
    """An external program mascot runs failed, timed out or is missing (exit code 5 on the command line).

    The message names the program and ends with the last line of its output, so a
    user sees what make, the compiler or QEMU said; it is not the solver's failure and
    not the user's input.
    """


class BuildError(ToolError):
    """The C compiler or make failed, or is missing (a :class:`ToolError`, exit code 5)."""


class ContradictionError(MascotError, RuntimeError):
    """A result contradicts a certificate mascot issued (a certified design's run leaves its region or
    diverges): a defect in mascot, reported with the time, agent and signal (exit code 4)."""


class MascotWarning(UserWarning):
    """Something in a valid design that is probably not what was meant (the command line prints it as one line)."""
