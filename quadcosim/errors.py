"""The project's own errors: one base class, and what each kind means for the command line.

Every error quadcosim raises on purpose derives from `QuadcosimError` and carries the exit code
the `quadcosim` command ends with (README, "Exit codes"):

    2  bad input or environment: a flag, file or value, a missing compiler, a port in use
    3  the flight itself failed: aborted or diverged, partial results written
    4  a campaign left flights not flown (its cluster or workers were lost): every flight
       that flew is stored, `--resume` flies the rest

Anything else that escapes a command is a bug in quadcosim: the command keeps its traceback and
Python ends it with exit code 1. Each subclass also derives from the builtin it refines
(ValueError for bad values, RuntimeError for failures, OSError for the environment), so code
that catches builtins keeps working.
"""

from __future__ import annotations

BAD_INPUT_EXIT_CODE = 2
FLIGHT_FAILED_EXIT_CODE = 3
NOT_FLOWN_EXIT_CODE = 4
INTERRUPTED_EXIT_CODE = 130


class QuadcosimError(Exception):
    """Base of every error quadcosim raises on purpose; `exit_code` is the command's."""

    exit_code = BAD_INPUT_EXIT_CODE


class InputError(QuadcosimError, ValueError):
    """A flag, file or value the user gave is not acceptable; the message names it."""


class SetupError(QuadcosimError, OSError):
    """The environment cannot do what was asked (socket in use, process that will not start)."""


class FlightFailed(QuadcosimError, RuntimeError):
    """The flight itself failed (aborted or diverged); partial results were kept."""

    exit_code = FLIGHT_FAILED_EXIT_CODE


class FlightsNotFlown(QuadcosimError, RuntimeError):
    """A campaign ended with flights the machinery lost (a lost scheduler, workers that kept
    dying): not results, not stored; `--resume` flies them."""

    exit_code = NOT_FLOWN_EXIT_CODE


def picklable(error: Exception) -> Exception:
    """The error itself if it survives pickling (to cross to another process), else a
    RuntimeError saying what it was."""
    import pickle

    try:
        pickle.loads(pickle.dumps(error))
    except Exception:  # noqa: BLE001 - any failure to pickle
        return RuntimeError(f"{type(error).__name__}: {error}")
    return error
