"""One exception hierarchy for the whole library.

Every error a user can cause (a bad file, a bad value, an image the estimator cannot use, a
robot link that fails) is an :class:`HbvsError` whose message says what went wrong and what to
do. The command-line interface prints such a message on one line and exits non-zero; it never
shows a traceback for them.
"""

from __future__ import annotations


class HbvsError(Exception):
    """Base class of every error hbvs raises on purpose."""


class ConfigError(HbvsError, ValueError):
    """A configuration value, file or command-line option is missing, malformed or out of range."""


class UsageError(ConfigError):
    """A command-line option's value is out of range (found after parsing): exit status 2."""


class InputError(HbvsError):
    """An input is missing, unreadable, or not of the expected kind: a file, an image or a time
    stamp handed to the library, a camera frame.
    """


class GeometryError(HbvsError, ValueError):
    """Arrays of the wrong shape, or a geometric quantity that is undefined for the input."""


class EstimationError(HbvsError):
    """The vision front end could not produce a usable estimate (few matches, degenerate fit)."""


class RobotError(HbvsError):
    """The robot link failed: port missing, vanished, or the robot answered unexpectedly."""


class OutputError(HbvsError):
    """An output could not be written whole (a full disk, a folder that vanished): the run's
    other files are kept.
    """


class SourceEnded(InputError):
    """An image source has no more frames (the end of a recording): not a fault."""


class HbvsWarning(UserWarning):
    """A soft check failed and hbvs went on, saying what it did instead (a calibration file that
    disagrees with camera_info, used anyway). Issued with :func:`warnings.warn`; the command-line
    interface shows each as one line ``warning: MESSAGE`` on stderr.
    """
