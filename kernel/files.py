"""Reading and writing files safely: regular files only, no writes through symbolic links.

Every file mascot writes goes through :func:`atomic_file` (or :func:`write_file`): the
bytes go to a new temporary file in the destination's folder, created exclusively
(``O_CREAT | O_EXCL | O_NOFOLLOW``) under an unpredictable name, and that file is
renamed over the destination with :func:`os.replace` only when it is complete; or, for a
command without ``--force`` (``replace=False``), linked to the destination only if
nothing is there by then (:func:`_publish`), so that a file which appeared after the
command's up-front check is never replaced. A
destination that is a symbolic link is refused (:class:`~.errors.UsageError` naming the
caller's option) instead of being written through; since a rename replaces a link
planted after that check rather than following it, no write ever reaches a link's
target. A failed write removes its temporary file and leaves the destination as it was.
:func:`open_append` opens a file for appending the same way (never through a link,
regular files only).

Every design or sweep file mascot reads goes through :func:`read_regular_file`: the path
must be a regular file (a FIFO, a device, a socket or a directory is a
:class:`~.errors.DesignError` naming the file, so nothing blocks on a pipe that never
delivers), it is opened with ``O_NONBLOCK`` where the platform has it, checked again on
the open descriptor and read up to a limit.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from .errors import DesignError, UsageError

__all__ = ["atomic_file", "write_file", "refuse_link", "refuse_links_below", "open_append", "read_regular_file",
           "file_kind", "check_writable", "check_replaceable", "check_output_folder"]

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_BINARY = getattr(os, "O_BINARY", 0) | getattr(os, "O_CLOEXEC", 0)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)
_NOCTTY = getattr(os, "O_NOCTTY", 0)
_MISSING = (errno.ENOENT, errno.ENOTDIR, errno.ELOOP)


def file_kind(mode: int) -> str:
    """What a ``st_mode`` is, in words: ``"a regular file"``, ``"a named pipe (FIFO)"``, ..."""
    for test, name in ((stat.S_ISREG, "a regular file"), (stat.S_ISDIR, "a directory"),
                       (stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISLNK, "a symbolic link")):
        if test(mode):
            return name
    return "not a regular file"


def refuse_link(path: str | Path, option: str) -> None:
    """Raise :class:`~.errors.UsageError` (naming ``option``) if ``path`` itself is a symbolic link."""
    try:
        link = os.path.islink(path)
    except (OSError, ValueError):
        link = False
    if link:
        raise UsageError(f"{path} is a symbolic link; mascot does not write through links "
                         "(remove it or give another path)", option=option)


def _status(path: Path, option: str) -> os.stat_result | None:
    """``os.stat(path)`` (following links), None when nothing is there; any other failure a UsageError."""
    try:
        return os.stat(path)
    except OSError as exc:
        if exc.errno in _MISSING:
            return None
        raise UsageError(f"cannot use {path}: {exc.strerror or exc}", option=option) from None  # a name too long
    except ValueError as exc:  # a NUL byte in the name
        raise UsageError(f"cannot use {path!r}: {exc}", option=option) from None


def check_replaceable(path: str | Path, *, option: str, force: bool) -> Path:
    """Refuse a destination file that is a link, a directory, or exists without ``force``; return it as a Path."""
    p = Path(path)
    refuse_link(p, option)
    st = _status(p, option)
    if st is not None and not force:
        raise UsageError(f"{p} exists; use --force to overwrite it", option=option)
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise UsageError(f"{p} is a directory", option=option)
    return p


def check_writable(path: str | Path, *, option: str, folder: bool = False) -> None:
    """Refuse, before any work, a destination mascot could not write.

    ``path`` is a file to write (``folder=False``: its folder must exist and take a new
    file; ``path`` must not be a folder) or a folder to write into (``folder=True``: it,
    or the nearest existing folder above it, must take a new file; it must not be a
    file). Writability is tested by creating and removing a probe file, not by
    permission bits, so it holds for root and on read-only mounts too.

    Raises
    ------
    UsageError
        Naming ``option``, with the reason (a name too long or holding a NUL byte too).
    """
    p = Path(path)
    refuse_link(p, option)
    st = _status(p, option)
    if folder:
        if st is not None and not stat.S_ISDIR(st.st_mode):
            raise UsageError(f"{p} exists and is not a directory", option=option)
        target = p
        while _status(target, option) is None:
            if target.parent == target:
                break
            target = target.parent
        if not target.is_dir():
            raise UsageError(f"cannot create {p}: {target} is not a directory", option=option)
    else:
        if st is not None and stat.S_ISDIR(st.st_mode):
            raise UsageError(f"{p} is a directory, expected a file", option=option)
        target = p.parent if str(p.parent) else Path(".")
        above = _status(target, option)
        if above is None or not stat.S_ISDIR(above.st_mode):
            why = "is not a directory" if above is not None else "does not exist"
            raise UsageError(f"cannot write {p}: the folder {target} {why}", option=option)
    try:
        fd, probe = _temporary(target / ".mascot-write-probe", option)
    except OSError as exc:
        raise UsageError(f"cannot write {p}: {target} is not writable ({exc.strerror or exc})", option=option) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)


def refuse_links_below(folder: str | Path, option: str) -> None:
    """Refuse a symbolic link, or anything but a regular file or a folder, anywhere below ``folder``.

    The whole tree is walked without following links (``folder`` itself may be a link:
    that is where the user sent the output). A link below it (``DIR/build/lib`` planted
    to point outside) would let a build or a writer put files outside ``folder``; a FIFO
    or a device would make a compiler writing there block or write into the device.

    Raises
    ------
    UsageError
        Naming ``option`` and the first such entry (in sorted order, depth first).
    """
    stack = [Path(folder)]
    while stack:
        here = stack.pop()
        try:
            with os.scandir(here) as it:
                entries = sorted(it, key=lambda e: e.name, reverse=True)
        except OSError as exc:
            raise UsageError(f"cannot read {here}: {exc.strerror or exc}", option=option) from None
        for e in entries:
            path = Path(here) / e.name
            try:
                mode = e.stat(follow_symlinks=False).st_mode
            except OSError:  # removed meanwhile: nothing is there to write through
                continue
            if stat.S_ISLNK(mode):
                raise UsageError(f"{path} is a symbolic link inside the output folder; mascot does not write "
                                 "through links (remove it or choose another folder)", option=option)
            if stat.S_ISDIR(mode):
                stack.append(path)
            elif not stat.S_ISREG(mode):
                raise UsageError(f"{path} is {file_kind(mode)} inside the output folder, expected regular files and "
                                 "folders only (remove it or choose another folder)", option=option)


def check_output_folder(path: str | Path, *, option: str, force: bool) -> Path:
    """Refuse an output folder that is not a folder, is not empty without ``force``, or holds a link below it.

    A missing folder is fine (it will be created). See :func:`refuse_links_below`.

    Raises
    ------
    UsageError
        Naming ``option``.
    """
    p = Path(path)
    st = _status(p, option)
    if st is None:
        return p
    if not stat.S_ISDIR(st.st_mode):
        raise UsageError(f"{p} exists and is not a directory", option=option)
    try:
        empty = not os.listdir(p)
    except OSError as exc:
        raise UsageError(f"cannot read {p}: {exc.strerror or exc}", option=option) from None
    if not empty and not force:
        raise UsageError(f"{p} is not empty; use --force to write into it", option=option)
    refuse_links_below(p, option)
    return p


def _temporary(dest: Path, option: str) -> tuple[int, Path]:
    """A new file beside ``dest``, created exclusively under an unpredictable name: (descriptor, path)."""
    folder = dest.parent
    stem = dest.name[:80]
    for _ in range(16):
        tmp = folder / f".{stem}.{secrets.token_hex(8)}.tmp"
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _BINARY, 0o666), tmp
        except FileExistsError:
            continue
    raise UsageError(f"cannot create a temporary file in {folder}", option=option)


#: errno values of a file system that has no hard links (:func:`_publish` then claims the name with ``O_EXCL``).
_NO_HARD_LINKS = {getattr(errno, name) for name in ("EPERM", "ENOTSUP", "EOPNOTSUPP", "EXDEV", "EMLINK", "ENOSYS",
                                                     "EACCES") if hasattr(errno, name)}


def _publish(tmp: Path, dest: Path, *, replace: bool, option: str) -> None:
    """Put the complete file ``tmp`` at ``dest``: over what is there (``replace``), or only where nothing is.

    Without ``replace`` the last step is exclusive: a hard link ``dest`` -> ``tmp``
    (``os.link`` fails if ``dest`` exists, whatever appeared there since the caller's
    up-front check), then ``tmp`` is removed; where the file system has no hard links,
    ``dest`` is claimed by an ``O_CREAT | O_EXCL`` open and the file renamed over the claim.
    """
    if replace:
        os.replace(tmp, dest)
        return
    taken = UsageError(f"{dest} exists (it appeared while mascot worked); use --force to overwrite it",
                       option=option)
    try:
        os.link(tmp, dest, follow_symlinks=False)
    except FileExistsError:
        raise taken from None
    except OSError as exc:
        if exc.errno not in _NO_HARD_LINKS:
            raise
        try:
            os.close(os.open(dest, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _BINARY, 0o666))
        except FileExistsError:
            raise taken from None
        os.replace(tmp, dest)
        return
    with contextlib.suppress(OSError):
        os.unlink(tmp)


@contextlib.contextmanager
def atomic_file(path: str | Path, *, option: str, text: bool = False, encoding: str = "utf-8",
                newline: str | None = None, fsync: bool = False, replace: bool = True) -> Iterator[IO]:
    """Open a new temporary file that replaces ``path`` when the ``with`` block ends without error.

    Parameters
    ----------
    path : str or Path
        The destination. A symbolic link there is refused; an existing regular file is
        replaced (keeping its permission bits) when ``replace``.
    option : str
        The option that named the destination (``"-o"``), for the :class:`~.errors.UsageError`.
    replace : bool
        Whether the file may replace one at ``path``. ``False`` (a command without
        ``--force``) makes the final step exclusive (:func:`_publish`): a file that
        appeared at ``path`` after the command's up-front check, such as the output of a
        second run started at the same time, is kept and this write refused.
    text : bool
        Yield a text file (``encoding``, ``newline`` as for :func:`open`) instead of a binary one.
    fsync : bool
        Flush the file to the disk before the rename.

    Yields
    ------
    file object
        Write the destination's content to it.

    Raises
    ------
    UsageError
        ``path`` is a symbolic link, or its folder has no room for a temporary file, or
        (``replace=False``) a file is at ``path`` when the write completes.
    OSError
        The folder does not exist or cannot be written (the caller words it).
    """
    dest = Path(path)
    refuse_link(dest, option)
    try:
        st = os.stat(dest)
        keep = stat.S_IMODE(st.st_mode) if stat.S_ISREG(st.st_mode) else None
    except (OSError, ValueError):
        keep = None
    fd, tmp = _temporary(dest, option)
    try:
        if keep is not None and hasattr(os, "fchmod"):
            os.fchmod(fd, keep)
        mode = "w" if text else "wb"
        with os.fdopen(fd, mode, encoding=encoding if text else None, newline=newline if text else None) as f:
            fd = -1  # the file object owns it now
            yield f
            f.flush()
            if fsync:
                os.fsync(f.fileno())
        refuse_link(dest, option)
        _publish(tmp, dest, replace=replace, option=option)
    except BaseException:
        if fd >= 0:
            os.close(fd)
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_file(path: str | Path, data: bytes | str, *, option: str, encoding: str = "utf-8",
               fsync: bool = False, replace: bool = True) -> Path:
    """Write ``data`` (bytes, or text in ``encoding``) to ``path`` through :func:`atomic_file`; return the path.

    ``replace=False``: refuse (a :class:`~.errors.UsageError` naming ``option``) a file that
    is at ``path`` when the write completes, instead of replacing it.
    """
    blob = data.encode(encoding) if isinstance(data, str) else bytes(data)
    with atomic_file(path, option=option, fsync=fsync, replace=replace) as f:
        f.write(blob)
    return Path(path)


def open_append(path: str | Path, *, option: str) -> int:
    """A descriptor of ``path`` opened for reading and appending (created if missing), never through a link.

    Raises
    ------
    UsageError
        ``path`` is a symbolic link or not a regular file.
    OSError
        It cannot be opened.
    """
    flags = os.O_RDWR | os.O_APPEND | os.O_CREAT | _NOFOLLOW | _BINARY | _NONBLOCK | _NOCTTY
    refuse_link(path, option)
    try:
        fd = os.open(path, flags, 0o666)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            refuse_link(path, option)
        raise
    try:
        kind = os.fstat(fd).st_mode
        if not stat.S_ISREG(kind):
            raise UsageError(f"{path} is {file_kind(kind)}, expected a regular file", option=option)
        if _NONBLOCK and hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return fd


def read_regular_file(path: str | Path, *, limit: int, expected: str = "a regular file", key: str | None = None,
                      source: str | None = None) -> bytes:
    """The bytes of ``path`` if it is a regular file of at most ``limit`` bytes.

    Parameters
    ----------
    path : str or Path
        The file (a symbolic link to a regular file is read).
    limit : int
        The largest size accepted, in bytes.
    expected : str
        What the file should be, for the messages (``"a design file (.toml)"``).
    key : str, optional
        The key or option that named the file (``"base"``), for the :class:`~.errors.DesignError`.
    source : str, optional
        How to name the file in messages (default ``str(path)``).

    Raises
    ------
    DesignError
        Missing, not a regular file (a FIFO, a device, a directory: checked before the
        open, which never blocks, and again on the open file), larger than ``limit``, or
        unreadable.
    """
    source = str(path) if source is None else source

    def fail(message: str) -> DesignError:
        return DesignError(message, key=key, source=source)

    try:
        st = os.stat(path)
    except OSError as exc:
        if exc.errno in _MISSING:
            raise fail("no such file") from None
        raise fail(f"cannot open: {exc.strerror or exc}") from None
    except ValueError as exc:  # a NUL byte in the name
        raise fail(f"cannot open: {exc}") from None
    _require_regular(st.st_mode, expected, fail)
    if st.st_size > limit:
        raise fail(f"file is {st.st_size} bytes, more than the limit of {limit}")
    try:
        fd = os.open(path, os.O_RDONLY | _BINARY | _NONBLOCK | _NOCTTY)
    except OSError as exc:
        raise fail(f"cannot read: {exc.strerror or exc}") from None
    try:
        _require_regular(os.fstat(fd).st_mode, expected, fail)  # the path may have changed since the stat
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise fail(f"cannot read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if size > limit:
        raise fail(f"file is more than the limit of {limit} bytes")
    return b"".join(chunks)


def _require_regular(mode: int, expected: str, fail) -> None:
    if not stat.S_ISREG(mode):
        raise fail(f"is {file_kind(mode)}, expected {expected}")
