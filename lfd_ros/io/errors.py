"""Errors of lfd_ros.io."""

from lfd_ros.errors import LfdError


class LfdIOError(LfdError):
    """Base of lfd_ros.io errors."""


class BagError(LfdIOError):
    """A bag cannot be read or written (missing, corrupt, wrong types, ...)."""


class StoreError(LfdIOError):
    """The skill store cannot be read or written."""


class RecordingError(LfdIOError):
    """A recording cannot be started, written or stopped (bad name, busy, disk, ...)."""


class PathError(LfdIOError):
    """A requested path is empty, missing, or outside the configured roots."""


class BagArgumentError(BagError, ValueError):
    """A bad argument of a bag writer or reader (an unknown storage, ...)."""


class RecordingArgumentError(RecordingError, ValueError):
    """A bad setting of a recording writer (a flush period out of range, ...)."""


class StoreCorruptError(StoreError, ValueError):
    """A stored task or skill fails its checksum or cannot be decoded."""
