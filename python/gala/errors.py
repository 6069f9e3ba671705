"""Exceptions raised by gala: one class per error code of the C++ library.

Every gala error is a :class:`gala.Error` with the parts of the C++ error's context
that are known (``path``, ``episode``, ``frame``, ``side``, ``field``, else ``None``),
the bare ``message`` and the ``code``. ``str(error)`` is the C++ tools' message, e.g.
``checksum mismatch, shard-00000.gshard, episode hand-000, field arrays/points``.
Each class also derives from the closest built-in exception, so ``except ValueError``
catches invalid arguments.
"""


class Error(Exception):
    """A gala error: ``code``, ``message`` and where it happened."""

    def __init__(self, text, *, code="internal", message=None, path=None, episode=None,
                 frame=None, side=None, field=None):
        super().__init__(text)
        self.code = code
        self.message = text if message is None else message
        self.path = path
        self.episode = episode
        self.frame = frame
        self.side = side
        self.field = field


class InvalidArgumentError(Error, ValueError):
    """Bad input data or a bad option value."""


class UsageError(InvalidArgumentError):
    """A bad request (the tools' exit code 2)."""


class NotFoundError(Error, LookupError):
    """A file, key, episode or joint that does not exist."""


class IoError(Error, OSError):
    """The operating system refused a read or write."""


class DataLossError(Error):
    """A damaged file: checksum, truncation, bad magic."""


class UnsupportedError(Error, NotImplementedError):
    """A valid request that this build or file version cannot serve."""


class InternalError(Error, RuntimeError):
    """A bug in gala."""


_BY_CODE = {
    "invalid_argument": InvalidArgumentError,
    "usage": UsageError,
    "not_found": NotFoundError,
    "io_error": IoError,
    "data_loss": DataLossError,
    "unsupported": UnsupportedError,
    "internal": InternalError,
}


def error_class(code):
    """The exception class of a C++ status code name (used by the extension)."""
    return _BY_CODE.get(code, InternalError)
