"""Domain errors of pneumo-twin.

The physics core raises :class:`DomainError` (a ``ValueError``) for a parameter outside its
physical range; commands and nodes catch it and report one line, never a traceback.

Every message shows a bad value through :func:`excerpt`, which is bounded in length and in
work: a value that YAML aliases expand to billions of items, or an integer of a million digits,
is shown as a short excerpt without being rendered whole.

Offers: DomainError, ConfigError, SimulationError, TextFileError, excerpt, read_text_file.
"""

import codecs
import math

__all__ = ["DomainError", "ConfigError", "SimulationError", "TextFileError", "excerpt",
           "read_text_file", "EXCERPT_LENGTH"]

EXCERPT_LENGTH = 80
"""Longest excerpt of a value in an error message [characters]."""

_MAX_DEPTH = 8  # nesting shown in an excerpt before "..."
_HUGE_INT_BITS = 3000  # ints with more bits than this are described, not printed


def _pieces(value, depth):
    """The text of ``value`` as a lazy stream of short pieces (so a caller can stop early)."""
    if isinstance(value, bool) or value is None:
        yield str(value)
    elif isinstance(value, int):
        if value.bit_length() > _HUGE_INT_BITS:
            yield f"<an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits>"
        else:
            yield str(value)
    elif isinstance(value, float):
        yield f"{value:g}"
    elif isinstance(value, str):
        yield repr(value[:EXCERPT_LENGTH + 1])
    elif isinstance(value, (bytes, bytearray)):
        yield repr(bytes(value[:EXCERPT_LENGTH + 1]))
    elif isinstance(value, (dict, list, tuple, set, frozenset)):
        if depth >= _MAX_DEPTH:
            yield "..."
            return
        is_map = isinstance(value, dict)
        yield "{" if is_map or isinstance(value, (set, frozenset)) else "["
        for index, item in enumerate(value.items() if is_map else value):
            if index:
                yield ", "
            if is_map:
                yield from _pieces(item[0], depth + 1)
                yield ": "
                yield from _pieces(item[1], depth + 1)
            else:
                yield from _pieces(item, depth + 1)
        yield "}" if is_map or isinstance(value, (set, frozenset)) else "]"
    else:
        yield f"<{type(value).__name__}>"


def excerpt(value, limit=EXCERPT_LENGTH):
    """``value`` as text for an error message, at most ``limit`` characters and one line.

    The text is produced piece by piece and stops at ``limit``, so its cost does not depend on
    the size of ``value`` (a YAML alias bomb, a huge integer, deep nesting).

    Parameters
    ----------
    value : object
        Numbers, strings, mappings, lists (nested), anything else by its type name.
    limit : int, optional
        Longest text returned [characters].

    Returns
    -------
    str
        Floats as ``%g``, strings quoted; ``...`` marks a cut.

    Examples
    --------
    >>> excerpt(1.5e-3)
    '0.0015'
    >>> excerpt(list(range(1000)), limit=20)
    '[0, 1, 2, 3, 4, 5...'
    """
    text, size = [], 0
    for piece in _pieces(value, 0):
        text.append(piece)
        size += len(piece)
        if size > limit:
            break
    joined = "".join(text)
    if len(joined) > limit:
        joined = joined[:max(limit - 3, 1)] + "..."
    return joined


class TextFileError(ValueError):
    """A file that cannot be read as UTF-8 text; the message names the file and the reason."""

    def __init__(self, path, problem):
        self.path, self.problem = str(path), problem
        super().__init__(f"{path}: {problem}")


_BOMS = ((codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"),
         (codecs.BOM_UTF16_LE, "UTF-16"), (codecs.BOM_UTF16_BE, "UTF-16"))


def read_text_file(path, *, max_bytes=None):
    """The text of a UTF-8 file (a leading BOM is dropped).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    max_bytes : int, optional
        Largest file accepted [B].

    Returns
    -------
    str

    Raises
    ------
    TextFileError
        Unreadable, too large, or not UTF-8 (UTF-16/32 named when its BOM shows it, else the
        offset of the first bad byte), or holding NUL bytes (a binary file).
    """
    try:
        with open(path, "rb") as stream:
            data = stream.read() if max_bytes is None else stream.read(max_bytes + 1)
    except OSError as error:
        raise TextFileError(path, f"cannot read: {error.strerror or error}") from None
    if max_bytes is not None and len(data) > max_bytes:
        raise TextFileError(path, f"larger than {max_bytes} B: not a configuration or record")
    for bom, name in _BOMS:
        if data.startswith(bom):
            raise TextFileError(path, f"the file is {name} text; save it as UTF-8")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise TextFileError(path, f"not UTF-8 text (byte 0x{data[error.start]:02x} at offset "
                                  f"{error.start}); save it as UTF-8") from None
    if "\x00" in text:
        raise TextFileError(path, f"not a text file (a NUL byte at offset "
                                  f"{text.index(chr(0))}); save it as UTF-8 text")
    return text


class DomainError(ValueError):
    """A parameter outside its allowed range.

    Parameters
    ----------
    parameter : str
        Name (or dotted key path) of the bad parameter, e.g. ``"orifice.sonic_conductance"``.
    value : object
        The rejected value.
    constraint : str
        The allowed range with its unit, e.g. ``"> 0 m^3/(s Pa)"``.
    """

    def __init__(self, parameter, value, constraint):
        self.parameter = parameter
        self.value = value
        self.constraint = constraint
        shown = repr(value) if isinstance(value, float) else excerpt(value)
        super().__init__(f"{parameter} = {shown}: must be {constraint}")


class ConfigError(ValueError):
    """One or more problems in a configuration file.

    ``problems`` holds one line per problem, each naming the file, the key path, the bad value
    and the allowed range; ``str()`` joins them with newlines.
    """

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class SimulationError(RuntimeError):
    """A simulation that cannot go on or does not converge: integrator step-size underflow,
    a piston that never reaches its end-stop, no periodic steady state within the cycle limit.
    The message names the unit, the time and the reason."""
