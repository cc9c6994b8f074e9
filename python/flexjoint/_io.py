"""Files a user names: reading a configuration or a spec, writing an output.

Reading (`read_text`): a regular file is read as it is; a pipe or FIFO (``--config <(...)``,
``--config /dev/stdin`` from a pipe) is read with a deadline, so a FIFO that no program writes to is
an error after `PIPE_SECONDS` instead of a hang; a directory, a socket or a device is an error; more
than `MAX_INPUT_BYTES` (``/dev/zero``) is an error; bytes that are not UTF-8 are an error. Every
error is `error(message)` with the path in the message (the caller's ConfigError / SpecError).

Writing (`atomic_write`): the data goes to a temporary file in the destination's folder, is flushed
to the disk, then renamed over the destination; on any failure (a full disk, an interrupt) the
temporary file is removed, so the destination is either the complete new file or what it was before.
`check_output_file` refuses a destination that exists and is not a regular file (``/dev/full``, a
FIFO): a rename would replace the device node, a write would never fail or never end.
"""
from __future__ import annotations

import contextlib
import os
import select
import shutil
import stat
import tempfile
import time
from pathlib import Path
from typing import Callable, Iterator

MAX_INPUT_BYTES = 16 * 2 ** 20   # a configuration or a spec is a few kB
PIPE_SECONDS = 5.0               # a pipe must deliver its whole text within this


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device")):
        if test(mode):
            return name
    return "not a regular file"


def read_bytes(path: str | Path, what: str, error: Callable[[str], Exception]) -> bytes:
    """The bytes of the file `path` names (`what`: how the message names it, e.g. "configuration
    file"). Never blocks longer than PIPE_SECONDS on a pipe or FIFO."""
    name = repr(str(path))
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{what} {name} not found") from None
    except IsADirectoryError:
        raise error(f"{what} {name} is a directory, not a TOML file") from None
    except PermissionError:
        raise error(f"{what} {name}: permission denied") from None
    except OSError as exc:
        raise error(f"{what} {name}: {exc.strerror or exc}") from None
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise error(f"{what} {name} is a directory, not a TOML file")
        if stat.S_ISREG(mode):
            os.set_blocking(fd, True)
            chunks, total = [], 0
            while True:
                b = os.read(fd, 1 << 20)
                if not b:
                    break
                chunks.append(b)
                total += len(b)
                if total > MAX_INPUT_BYTES:
                    raise error(f"{what} {name} is larger than {MAX_INPUT_BYTES // 2 ** 20} MiB: not a TOML file")
            return b"".join(chunks)
        if not stat.S_ISFIFO(mode):
            raise error(f"{what} {name} is {_kind(mode)}, not a TOML file")
        return _read_pipe(fd, name, what, error)
    except OSError as exc:
        raise error(f"{what} {name}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def _read_pipe(fd: int, name: str, what: str, error) -> bytes:
    deadline = time.monotonic() + PIPE_SECONDS
    poller = select.poll()
    poller.register(fd, select.POLLIN | select.POLLHUP)
    chunks, total = [], 0
    while True:
        left = deadline - time.monotonic()
        if left <= 0 or not poller.poll(max(1, int(left * 1000))):
            got = f"{total} bytes and no end" if total else "nothing"
            raise error(f"{what} {name} is a FIFO or pipe that delivered {got} within {PIPE_SECONDS:g} s "
                        "(no program writes to it?)")
        try:
            b = os.read(fd, 1 << 16)
        except BlockingIOError:
            continue
        if not b:
            return b"".join(chunks)
        chunks.append(b)
        total += len(b)
        if total > MAX_INPUT_BYTES:
            raise error(f"{what} {name} delivered more than {MAX_INPUT_BYTES // 2 ** 20} MiB: not a TOML file")


def read_text(path: str | Path, what: str, error: Callable[[str], Exception]) -> str:
    """As read_bytes, decoded as UTF-8 (an error naming the first bad byte otherwise)."""
    data = read_bytes(path, what, error)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.start}): not a TOML file") from None


def check_output_file(path: str | Path, what: str, error: Callable[[str], Exception]) -> Path:
    """Refuse an output path that exists and is not a regular file (a device, a FIFO, a socket, a
    directory): writing there cannot be atomic, and /dev/full or a FIFO would not fail as a disk does."""
    p = Path(path)
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        return p
    except OSError as exc:
        raise error(f"{what} {str(path)!r}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        raise error(f"{what} {str(path)!r} is {_kind(mode)}, not a file it can replace")
    return p


def atomic_write(path: str | Path, write: Callable[[object], None]) -> Path:
    """Call write(fh) on a temporary file beside `path` (binary mode), flush it to the disk and rename
    it to `path`; on any failure, or an interrupt, remove the temporary file and re-raise."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


@contextlib.contextmanager
def staged_directory(out: str | Path) -> Iterator[Path]:
    """A fresh folder beside `out` to write a command's many files into; when the block ends normally
    they are moved into `out` (created if missing; files of the same name replaced, others kept), a
    signal during the few renames acted on after them (_interrupt.deferred); when it raises (an error, an interrupt) the staging
    folder is removed and `out` is as it was. So an interrupted `reproduce` leaves no half-written folder."""
    out = Path(out)
    parent = out.parent if str(out.parent) else Path(".")
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    from ._interrupt import deferred
    with deferred():   # a signal during the renames is acted on after them: --out is complete then
        out.mkdir(parents=True, exist_ok=True)
        for src in sorted(stage.rglob("*")):
            if src.is_dir():
                continue
            dst = out / src.relative_to(stage)
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dst)
        shutil.rmtree(stage, ignore_errors=True)
