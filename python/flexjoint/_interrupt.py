"""The signal policy of the command line (``flexjoint ...``, ``python -m flexjoint[.module]``).

One policy for every command, installed by ``flexjoint/__init__.py`` before anything else is imported
when the process is the command line (`command_line()`), never when flexjoint is imported as a library
(a host program keeps its own handlers):

- SIGINT (Ctrl-C) and SIGTERM raise KeyboardInterrupt in the main thread, at any moment from the
  package's first line on; the command cleans up (a partial output is removed, a sweep keeps its
  finished runs for --resume), prints ONE line ("flexjoint: interrupted") and exits 130 (SIGTERM: 143).
- Never swallowed: a KeyboardInterrupt that Python "ignores" (raised inside a finalizer or a ctypes
  callback) is raised again 10 ms later in the main thread (`unraisable`, through SIGALRM, which the
  command line owns), and a command that returns after an interrupt that library code swallowed
  (``except BaseException: pass``) all the same exits 130, not 0 (`finish`).
- A second signal during the clean-up ends the process at once (exit 130, the same line).
- After the command's work is done (`finish`: its files are complete, every output being written
  atomically), SIGINT and SIGTERM are ignored: a signal then changes nothing, the command exits with its
  own status (late in the interpreter's exit Python puts back the default action of a signal it
  handled, and a signal there, delivered to any thread, killed the process silently).
- `deferred()`: a block a signal must not cut in half (reproduce's final renames) acts on it at its end.
  An interrupted command ends through os._exit: CPython would otherwise turn exit 130 into a death by
  SIGINT (-2) when the KeyboardInterrupt had ended code that an extension module ran at an import.
- Not covered: the interpreter's own start-up before the package's first line runs (Python's
  initialization, site, runpy finding the package: milliseconds, more on a loaded machine); a signal
  there is Python's (a KeyboardInterrupt traceback, or before Python has a handler, a death by SIGINT).

The status of an interrupt is 128 + the signal number (130 SIGINT, 143 SIGTERM), as a shell reports it.
"""
from __future__ import annotations

import os
import sys

# _signal, the builtin module (loaded with the interpreter), not signal.py: importing signal.py builds its
# enums (milliseconds on a loaded machine), and this module is imported before the policy is in place.
import _signal as signal

_state = {"signum": 0, "installed": False, "redeliver": False, "done": False, "defer": False, "pending": False}
SIGNALS = tuple(s for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None)) if s is not None)


def command_line() -> bool:
    """Whether this process is flexjoint's command line: ``python -m flexjoint[.module] ...`` or the
    ``flexjoint`` console script (not ``python -m otherpackage`` that imports flexjoint, not ``-c``)."""
    orig = list(getattr(sys, "orig_argv", None) or [])
    args = orig[1:]
    i = 0
    while i < len(args):
        a = args[i]
        if a == "-m":
            mod = args[i + 1] if i + 1 < len(args) else ""
            return mod == "flexjoint" or mod.startswith("flexjoint.")
        if a.startswith("-m"):
            return a[2:] == "flexjoint" or a[2:].startswith("flexjoint.")
        if a in ("-c", "-") or a.startswith("-c"):
            return False
        if a in ("-W", "-X", "--check-hash-based-pycs"):
            i += 2
            continue
        if not a.startswith("-"):
            break   # a script path
        i += 1
    argv0 = (getattr(sys, "argv", None) or [""])[0] or ""
    return os.path.basename(argv0) == "flexjoint"


def library_error_line(exc: ImportError) -> str:
    """The command line's one line for a shared library that cannot be used (_lib.LibraryError)."""
    tried = getattr(exc, "tried", None)
    if tried:
        return (f"flexjoint: cannot load the shared library (tried {', '.join(tried)}); install the "
                "package (pip install .) or set FLEXJOINT_LIBRARY to a built libflexjoint.so\n")
    return f"{' '.join(str(exc).split())}\n"


def status() -> int:
    """The exit status of the interrupt that happened (130 if none was recorded, e.g. a KeyboardInterrupt
    raised by other means)."""
    return 128 + (_state["signum"] or signal.SIGINT)


def message() -> str:
    return "flexjoint: terminated" if _state["signum"] == getattr(signal, "SIGTERM", -1) else "flexjoint: interrupted"


def interrupted() -> bool:
    return bool(_state["signum"])


def _write(text: str) -> None:
    try:
        os.write(2, (text + "\n").encode())
    except OSError:
        pass


def _redeliver(signum, frame):
    """SIGALRM armed by unraisable(): raise the swallowed KeyboardInterrupt again, outside the finalizer
    (if it lands in one again, it is swallowed again and re-armed: it ends up in the command's code)."""
    if _state["redeliver"] and not _state["done"]:
        _state["redeliver"] = False
        raise KeyboardInterrupt


def _handler(signum, frame):
    if _state["defer"] and not _state["signum"]:   # inside deferred(): acted on when the block ends
        _state["signum"], _state["pending"] = signum, True
        return
    if _state["done"] or _state["signum"]:
        # after the work (finish), or a second signal during the clean-up: end now, same status and line
        _state["signum"] = _state["signum"] or signum
        try:
            sys.stdout.flush()
        except Exception:  # noqa: BLE001 - a closed or broken stdout: nothing to keep
            pass
        _write(message())
        os._exit(status())
    _state["signum"] = signum
    raise KeyboardInterrupt


def unraisable(hook_args) -> None:
    """sys.unraisablehook of the command line: a KeyboardInterrupt raised inside a finalizer or a
    callback (where Python would print "Exception ignored" and go on) is delivered again to the main
    thread; anything else is one warning line instead of a traceback."""
    exc = hook_args.exc_value
    if isinstance(exc, KeyboardInterrupt):
        if not _state["done"]:
            # not now (that would raise inside this hook, inside the finalizer): 10 ms later, in the main
            # thread, wherever it then is
            _state["redeliver"] = True
            _state["signum"] = _state["signum"] or signal.SIGINT
            signal.setitimer(signal.ITIMER_REAL, 0.01)
        return
    where = getattr(hook_args, "object", None)
    _write(f"flexjoint: warning: ignored {type(exc).__name__} in {where!r}: {' '.join(str(exc).split())}")


def install() -> None:
    """Install the policy (the command line only; idempotent)."""
    if _state["installed"]:
        return
    try:
        for s in SIGNALS:
            signal.signal(s, _handler)
        signal.signal(signal.SIGALRM, _redeliver)
    except ValueError:   # not the main thread: leave the process's handlers alone
        return
    sys.unraisablehook = unraisable
    _state["installed"] = True


def installed() -> bool:
    return _state["installed"]


class deferred:
    """A block that a signal must not cut in half (a few renames): a signal that arrives inside it is
    acted on (KeyboardInterrupt) when the block ends. Outside the command line a no-op."""

    def __enter__(self):
        self._was = _state["defer"]
        _state["defer"] = _state["installed"]
        return self

    def __exit__(self, *exc):
        _state["defer"] = self._was
        if _state["pending"] and not self._was:
            _state["pending"] = False
            raise KeyboardInterrupt
        return False


def _exit(code: int):
    """End the process now with `code`, after flushing what was printed. Not through the interpreter's exit:
    when the KeyboardInterrupt ended code that an extension module ran at an import (PyRun_String), CPython
    would turn any exit status into a death by SIGINT (-2) at exit (issue 25.12's check-gains case)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001 - a closed pipe: nothing to keep
            pass
    os._exit(code)


def interrupted_during_startup():
    """The package's import was interrupted (flexjoint/__init__.py): one line, exit 128 + signum, now."""
    _write(message())
    _exit(status())


def finish(code: int) -> int:
    """The exit status of a command that returned `code`: an interrupt that happened (and was swallowed
    somewhere) still makes it 128 + signum. From here on a signal ends the process at once."""
    if not _state["installed"]:
        return code
    try:
        # the work is done and its files are complete: from here on a signal changes nothing. Ignored, not
        # blocked: a signal may go to any thread (OpenBLAS's, say), and late in the interpreter's exit
        # Python puts back the default action for a signal it handled (not for an ignored one), which
        # killed the process silently (-2)
        for s in SIGNALS:
            signal.signal(s, signal.SIG_IGN)
    except KeyboardInterrupt:   # it arrived just now: recorded by the handler
        pass
    _state["done"] = True
    if _state["signum"]:
        if code != status():
            _write(message())
            code = status()
        _exit(code)   # every output is complete or removed by now
    return code
