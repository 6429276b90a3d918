"""Reading and writing the project's files without losing or half-writing one.

Every file the project writes goes through :func:`atomic_path` (or :func:`atomic_write`, its one-call form):
the content goes to a temporary file in the target's own folder, is flushed and fsync'ed, and is renamed onto
the target (``os.replace``, atomic on one file system). Any failure (a full disk, a file-size limit, an
exception while producing the content, Ctrl-C) removes the temporary file and leaves the old target as it was.
The target's folder must exist: nothing creates folders the user did not name.

Text inputs are read through :func:`read_text`, which bounds the size read (a stream such as ``/dev/zero`` is
never read whole), refuses binary data and says which byte is not UTF-8.
"""

from __future__ import annotations

import codecs
import contextlib
import gzip
import json
import os
import stat
import tempfile
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path

__all__ = ["MAX_INPUT_BYTES", "InputFileError", "OutputPathError", "atomic_path", "atomic_write",
           "ensure_folder", "load_json", "output_folder", "read_bytes", "read_text", "refuse_overwriting", "same_file"]

MAX_INPUT_BYTES = 256 * 1024 * 1024
"""Largest input file read [bytes] (256 MiB: a 10-minute full-body recording at 100 Hz is ~70 MiB of text)."""

TEMP_PREFIX = ".tfs-tmp-"
"""Prefix of the temporary files :func:`atomic_path` creates beside a target (removed on any failure)."""


class InputFileError(ValueError):
    """An input file that cannot be read as what it should be (too large, binary, not UTF-8)."""


class OutputPathError(ValueError):
    """An output path that cannot be written (its folder is missing, it is a folder, it is one of the inputs)."""


def output_folder(target: str | os.PathLike[str]) -> Path:
    """The folder ``target`` will be written into (checked by every writer, and by commands before they start).

    Parameters
    ----------
    target : str or os.PathLike
        The file to be written.

    Returns
    -------
    pathlib.Path
        Its folder (``.`` for a bare name).

    Raises
    ------
    OutputPathError
        The folder does not exist, or ``target`` is a folder.
    """
    target = Path(target)
    folder = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        raise OutputPathError(f"{target}: is a folder; name a file to write")
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise OutputPathError(f"{target}: the folder {folder} {what}; create it first or write elsewhere")
    return folder


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; renamed onto ``path`` when the block ends without error.

    The writer inside the block may open the yielded path by name (e.g. ``fig.savefig(tmp)``, a compiler's
    ``-o tmp``). On success the file is fsync'ed and renamed onto ``path``; on any exception it is removed and
    ``path`` is untouched. A symbolic link at ``path`` is written through (its target is replaced); a pipe or a
    device (``/dev/stdout``) is written in place.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.

    Yields
    ------
    pathlib.Path
        The temporary file to write (``path`` itself for a pipe or a device).

    Raises
    ------
    OutputPathError
        If the folder of ``path`` does not exist or ``path`` is a folder.
    """
    with contextlib.suppress(OSError):
        mode = os.stat(path).st_mode
        if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):  # a pipe or a device (/dev/stdout): nothing to replace
            yield Path(path)
            return
    target = Path(os.path.realpath(path)) if os.path.islink(path) else Path(path)
    folder = output_folder(target)
    suffix = "".join(target.suffixes[-2:])  # keeps .png / .csv / .txt.gz for writers that go by the extension
    fd, tmp_name = tempfile.mkstemp(prefix=TEMP_PREFIX + target.name[:40] + ".", suffix=suffix, dir=folder)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, target.stat().st_mode & 0o7777 if target.exists() else 0o666 & ~_umask())  # as open() would
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(exc, OSError):
            raise OSError(exc.errno, f"{target}: not written ({exc.strerror or exc}); the file there, if any, is "
                                     "unchanged") from exc
        raise


def _umask() -> int:
    """The process's file-creation mask (read without changing it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | os.PathLike[str], data: str | bytes, *, encoding: str = "utf-8") -> Path:
    """Write ``data`` to ``path`` atomically (:func:`atomic_path`).

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    data : str or bytes
        The content.
    encoding : str
        Encoding of text ``data``.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    payload = data.encode(encoding) if isinstance(data, str) else bytes(data)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(payload)
    return Path(path)


def ensure_folder(path: str | os.PathLike[str]) -> Path:
    """Create the output folder ``path`` itself if needed (never its parents).

    Parameters
    ----------
    path : str or os.PathLike
        The folder.

    Returns
    -------
    pathlib.Path
        The folder.

    Raises
    ------
    OutputPathError
        If ``path`` is a file, or its parent folder does not exist.
    """
    out = Path(path)
    if out.is_dir():
        return out
    if out.exists():
        raise OutputPathError(f"{out}: is a file, not a folder; name a folder to write into")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise OutputPathError(f"{out}: its parent folder {parent} does not exist; create it first or write elsewhere")
    out.mkdir()
    return out


_CHUNK_BYTES = 1 << 20


def _open_input(p: str, what: str):
    """``p`` opened for binary reading (through gzip for a ``.gz`` name); a folder is refused."""
    if os.path.isdir(p):
        raise InputFileError(f"{p}: is a folder; expected a {what}")
    return gzip.open(p, "rb") if p.endswith(".gz") else open(p, "rb")


def _too_large(p: str, what: str, max_bytes: int) -> InputFileError:
    """The error for a file larger than ``max_bytes``."""
    return InputFileError(f"{p}: more than {max_bytes / 2**20:g} MiB; a {what} is far smaller (is this the right "
                          "file?)")


def read_bytes(path: str | os.PathLike[str], *, what: str = "file", max_bytes: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of ``path`` (decompressed for a ``.gz`` name), at most ``max_bytes``: an endless stream is cut
    and refused, not read whole.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    what : str
        What the file should be, for the messages (e.g. ``'UI-PRMD angle file'``).
    max_bytes : int
        Largest size read [bytes] (default :data:`MAX_INPUT_BYTES`).

    Returns
    -------
    bytes

    Raises
    ------
    FileNotFoundError, PermissionError
        As ``open`` does (the message names the path).
    InputFileError
        If ``path`` is a folder, holds more than ``max_bytes``, or is a broken ``.gz`` file.
    """
    p = str(path)
    try:
        with _open_input(p, what) as fh:
            data = fh.read(max_bytes + 1)
    except (EOFError, gzip.BadGzipFile, zlib.error) as exc:
        raise InputFileError(f"{p}: not a readable gzip file ({exc}); expected a {what}") from None
    if len(data) > max_bytes:
        raise _too_large(p, what, max_bytes)
    return data


def read_text(path: str | os.PathLike[str], *, what: str = "file", max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The text of ``path`` (UTF-8, a byte-order mark stripped), read in chunks: binary data (a NUL byte), a
    byte that is not UTF-8 or more than ``max_bytes`` stop the reading at the chunk that shows it.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    what : str
        What the file should be, for the messages (e.g. ``'UI-PRMD angle file'``).
    max_bytes : int
        Largest size read [bytes] (default :data:`MAX_INPUT_BYTES`).

    Returns
    -------
    str

    Raises
    ------
    FileNotFoundError, PermissionError
        As ``open`` does.
    InputFileError
        As :func:`read_bytes`, and for binary data or a byte that is not UTF-8 (naming its line and offset).
    """
    p = str(path)
    decoder = codecs.getincrementaldecoder("utf-8-sig")()
    parts: list[str] = []
    n_read = n_lines = 0
    try:
        with _open_input(p, what) as fh:
            while chunk := fh.read(_CHUNK_BYTES):
                if b"\x00" in chunk:
                    raise InputFileError(f"{p}: binary data (NUL bytes), not a text {what}")
                try:
                    parts.append(decoder.decode(chunk))
                except UnicodeDecodeError as exc:
                    line = n_lines + chunk[: exc.start].count(b"\n") + 1
                    raise InputFileError(f"{p}: byte 0x{chunk[exc.start]:02x} at line {line} (byte "
                                         f"{n_read + exc.start}) is not UTF-8; save the {what} as UTF-8 text") from None
                n_read += len(chunk)
                n_lines += chunk.count(b"\n")
                if n_read > max_bytes:
                    raise _too_large(p, what, max_bytes)
            parts.append(decoder.decode(b"", final=True))
    except UnicodeDecodeError:
        raise InputFileError(f"{p}: ends inside a UTF-8 character; save the {what} as UTF-8 text") from None
    except (EOFError, gzip.BadGzipFile, zlib.error) as exc:
        raise InputFileError(f"{p}: not a readable gzip file ({exc}); expected a {what}") from None
    return "".join(parts)


def load_json(path: str | os.PathLike[str], *, what: str = "JSON file", max_bytes: int = MAX_INPUT_BYTES):
    """The JSON value in ``path``, read as :func:`read_text`; NaN/Infinity and deep nesting are refused.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    what : str
        What the file should be, for the messages (e.g. ``'UI-PRMD angle file'``).
    max_bytes : int
        Largest size read [bytes] (default :data:`MAX_INPUT_BYTES`).

    Returns
    -------
    object
        The decoded value (dict, list, str, number, bool or None).

    Raises
    ------
    FileNotFoundError
        If there is no such file.
    InputFileError
        For a file too large, binary, not UTF-8, not valid JSON, with a non-finite constant, or nested deeper
        than Python's recursion limit allows.
    """
    p = str(path)
    text = read_text(p, what=what, max_bytes=max_bytes)

    def no_constant(name: str):
        """Refuse NaN, Infinity and -Infinity."""
        raise InputFileError(f"{p}: {name} in the {what}; every number must be finite")

    try:
        return json.loads(text, parse_constant=no_constant)
    except json.JSONDecodeError as exc:
        raise InputFileError(f"{p}: not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno}); "
                             f"expected a {what}") from None
    except RecursionError:
        raise InputFileError(f"{p}: JSON nested too deeply to be a {what}") from None


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether ``a`` and ``b`` are one file (the same path, a hard link or a symbolic link to it).

    Parameters
    ----------
    a, b : str or os.PathLike
        The two paths.

    Returns
    -------
    bool
        False when either does not exist.
    """
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet): then they are not one file
        return False


def refuse_overwriting(outputs: Iterable[tuple[str, object]], inputs: Iterable[tuple[str, object]]) -> None:
    """Raise :class:`OutputPathError` when an output is one of the inputs.

    Parameters
    ----------
    outputs : iterable of (str, path or None)
        ``(label, path)`` pairs of the files to write; the labels (e.g. ``"-o"``) name them in the message.
    inputs : iterable of (str, path or None)
        ``(label, path)`` pairs of the files read (e.g. ``"MODEL"``). ``None`` paths are skipped.

    Raises
    ------
    OutputPathError
        An output is one of the inputs.
    """
    ins = [(label, p) for label, p in inputs if p is not None]
    for out_label, out in outputs:
        if out is None:
            continue
        for in_label, inp in ins:
            if same_file(out, inp):
                raise OutputPathError(f"{out_label} {out} is the input {in_label} {inp}; writing it would destroy "
                                      "the input: name another output file")
