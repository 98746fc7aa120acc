"""One exception family for everything drive-il raises on purpose.

User errors (a bad scenario file, an unknown policy name) are ``DriveILError``
subclasses; the CLI prints them as one line each and exits with code 2. An OSError
(disk full, permission denied) is a user error too, printed with its path. Anything
else escaping is a bug: the CLI saves its traceback to a file and prints one line
that points to it.
"""

from __future__ import annotations

from dataclasses import dataclass


class DriveILError(Exception):
    """Base class of every error drive-il raises deliberately."""


@dataclass(frozen=True)
class Problem:
    """One thing wrong with one field of one file.

    ``field`` is a dotted path into the document (``road.duration_s``), or
    ``""`` when the problem concerns the whole file.
    """

    file: str
    field: str
    message: str

    def __str__(self) -> str:
        """One line, always: a key or a value that holds a line break (YAML allows both) is shown escaped."""
        where = f"{self.file}: {self.field}" if self.field else self.file
        return "\\n".join(f"{where}: {self.message}".splitlines())


class ConfigError(DriveILError):
    """A configuration file is missing, malformed or inconsistent.

    Carries every problem found, so a user fixes them all in one pass.
    """

    def __init__(self, problems: list[Problem]) -> None:
        if not problems:
            raise ValueError("ConfigError needs at least one problem")
        self.problems = tuple(problems)
        super().__init__("\n".join(str(p) for p in self.problems))

    def __reduce__(self):
        """Pickled by its problems, so that one raised in a worker process reaches the driver whole."""
        return (type(self), (list(self.problems),))


class BackendError(DriveILError):
    """The simulator refused an operation or failed in a way the user can act on.

    Raised at an episode's reset or step, it ends that episode as an error episode and the job
    goes on (:mod:`drive_il.rollout.episode`).
    """


class TooManyErrors(DriveILError):
    """A job met ``max_consecutive_errors`` error episodes in a row and stopped (:mod:`drive_il.rollout.faults`)."""


class PolicyError(DriveILError):
    """A policy cannot be built or does not fit the scenario it is asked to drive."""


class ExecutorError(DriveILError):
    """The roll-out executor cannot start: Ray is not installed, its address is wrong or out of reach."""


class OutputError(DriveILError):
    """An output cannot be written where asked: it exists (no ``--resume``/``--force``), is in use, or the OS refused."""
