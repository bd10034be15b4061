"""Output files: written whole or not at all, where the user pointed, and nothing else left behind.

`write_output(path, data)` writes bytes or text; `output_file(path, suffix)` gives a path for a tool
that writes the file itself (Blender, usd-core). Both follow the same rules:

- `-` and `/dev/stdout` are standard output; `/dev/stderr`, `/dev/fd/N` and `/proc/self/fd/N` are
  those descriptors, written as they are (never reopened, so a shell's redirection is kept).
- A FIFO or a character device (`/dev/null`, a terminal) is written directly, never replaced.
- A regular file is written into a temporary file beside it and renamed over it only when
  everything succeeded. Through a symlink, the link's target is written (beside the target) and the
  link is kept. An existing file keeps its permission bits (and its owner, where the writer may
  set it); a new one gets 0666 & ~umask, as with any program.
- Every way the path can be wrong is a diagnostic, PCG070 to PCG075; the existing file is left as
  it was. A file the writer may not write (`os.access`) is refused, as a shell's `>` refuses it,
  although a rename could replace it.
- Temporary files are named `.pcgc-<pid>-<8 hex digits>.tmp<suffix>` (a tool's own temporary files
  start with that name too). They are removed on every failure, on SIGINT, and on SIGTERM or SIGHUP:
  while a write is in progress in the main thread, those signals raise `Terminated`, which unwinds
  (removing the files) and then ends the process by the same signal (proc3d.cli). SIGKILL leaves
  no chance to clean up; so before its first temporary file in a folder, a process removes the
  `.pcgc-*.tmp*` files there whose process is gone and that were last modified more than
  STALE_AFTER seconds ago (the age guards against a live writer in another PID namespace).
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import os
import pathlib
import re
import secrets
import shlex
import signal
import stat
import sys
import tempfile
import threading
import time
from collections.abc import Iterator

from proc3d.diagnostics import Diagnostic, PCGError, Source

STALE_AFTER = 600.0  # seconds since a dead process's temporary file last changed
_TEMP = re.compile(r"\.pcgc-(\d+)-[0-9a-f]{8}\.tmp")  # a prefix: extensions and tools' suffixes follow
_FD = re.compile(r"/dev/(stdout|stderr)|/dev/fd/(\d+)|/proc/self/fd/(\d+)")
_STD = {"stdout": 1, "stderr": 2}
_CHUNK = 1 << 20


class Terminated(SystemExit):
    """SIGTERM or SIGHUP during a write: unwinds like an exit with status 128 + signal."""

    def __init__(self, signum: int) -> None:
        super().__init__(128 + signum)
        self.signum = signum


@dataclasses.dataclass(frozen=True)
class _Target:
    shown: str  # the path as the user gave it, for messages
    fd: int | None = None  # write to this descriptor
    special: str | None = None  # a FIFO or character device, opened and written
    real: str = ""  # a regular file (existing or not), every symlink resolved
    mode: int | None = None  # its permission bits, when it exists
    owner: tuple[int, int] | None = None


def write_output(path: str, data: str | bytes) -> None:
    """Write `data` to `path` by the rules above; raise PCGError (PCG070–PCG075) if it cannot be."""
    blob = data.encode("utf-8") if isinstance(data, str) else data
    target = _target(path)
    if target.real:
        # No fsync: the rename makes it whole against a failing or killed process, which is the
        # promise; against a power cut too would cost a disk flush per file (thousands in a batch).
        with _replacing(target, "") as tmp, _mapped(target.shown), open(tmp, "wb") as fh:
            fh.write(blob)
        return
    with _mapped(target.shown):
        _write_stream(target, [blob])


@contextlib.contextmanager
def output_file(path: str, suffix: str = "") -> Iterator[str]:
    """A path (ending in `suffix`, which tools read as the format) for a tool to write; when the
    block succeeds it becomes `path` by the rules above. On failure nothing changes."""
    target = _target(path)
    if target.real:
        with _replacing(target, suffix) as tmp:
            yield tmp
        return
    # Standard output or a special file: the tool writes a scratch file, copied over when whole.
    folder = tempfile.gettempdir()
    with terminating(), contextlib.ExitStack() as stack:
        with _mapped(os.path.join(folder, ".pcgc-*.tmp")):
            tmp = stack.enter_context(scratch_file(folder, suffix))
        yield tmp
        with _mapped(target.shown), open(tmp, "rb") as fh:
            _write_stream(target, iter(lambda: fh.read(_CHUNK), b""))


@contextlib.contextmanager
def scratch_file(folder: str, suffix: str = "") -> Iterator[str]:
    """An empty temporary file in `folder`, named by the rule above; it and any file a tool made
    beside it under its name are removed at the end, whatever happens."""
    _sweep(folder)
    stem = os.path.join(folder, f".pcgc-{os.getpid()}-{secrets.token_hex(4)}.tmp")
    tmp = stem + suffix
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666)
    os.close(fd)
    whole = False
    try:
        yield tmp
        whole = True
    finally:
        if whole:  # renamed away, or a scratch file: only itself to remove (no listing per write)
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        else:  # and whatever a tool left under its name (pxr's .XXXXXX, Blender's @)
            _remove_prefixed(folder, os.path.basename(stem))


def make_folders(path: str) -> None:
    """`mkdir -p` for commands that create their output folders (extract, dataset, eval-llm)."""
    try:
        os.makedirs(path, exist_ok=True)
    except FileExistsError:  # `path` itself is a file
        raise _path_error(path, NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR))) from None
    except OSError as err:
        raise _path_error(path, err) from None
    except ValueError:
        raise _error("PCG075", f"cannot write '{path}': the path contains a NUL byte", "check the path", path) from None


# ── the target ────────────────────────────────────────────────────────────────────────────────


def _target(path: str) -> _Target:
    if path == "-":
        return _Target(path, fd=1)
    named = _FD.fullmatch(path)
    if named:
        return _Target(path, fd=int(named[2] or named[3]) if named[1] is None else _STD[named[1]])
    if path.endswith(("/", "/.", "/..")) or path in (".", ".."):
        raise _error("PCG071", f"cannot write '{path}': it names a folder", "add a file name to the path", path)
    try:
        real = os.path.realpath(path)
        st = os.stat(real)
    except FileNotFoundError:
        return _Target(path, real=real)  # a new file (its folder is checked when the write starts)
    except OSError as err:
        raise _path_error(path, err) from None
    except ValueError:
        raise _error("PCG075", f"cannot write '{path}': the path contains a NUL byte", "check the path", path) from None
    if stat.S_ISDIR(st.st_mode):
        raise _path_error(path, IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR)))
    if stat.S_ISFIFO(st.st_mode) or stat.S_ISCHR(st.st_mode):
        return _Target(path, special=real)
    if not stat.S_ISREG(st.st_mode):
        kind = "a block device" if stat.S_ISBLK(st.st_mode) else "a socket"
        raise _error(
            "PCG075",
            f"cannot write '{path}': it is {kind}",
            "pcgc writes regular files, FIFOs and character devices: pick another path",
            path,
        )
    if not os.access(real, os.W_OK, effective_ids=os.access in os.supports_effective_ids):
        if _read_only_fs(real):
            raise _path_error(path, OSError(errno.EROFS, os.strerror(errno.EROFS)))
        # A rename could replace it, but a shell's `>` would refuse: so does pcgc.
        hint = f"make it writable (chmod u+w {shlex.quote(path)}), or write elsewhere"
        raise _error("PCG072", f"cannot write '{path}': the file is read-only", hint, path)
    return _Target(path, real=real, mode=stat.S_IMODE(st.st_mode) & 0o777, owner=(st.st_uid, st.st_gid))


@contextlib.contextmanager
def _replacing(target: _Target, suffix: str) -> Iterator[str]:
    """A temporary file beside the target; renamed over it (with the target's mode) on success.
    Only this module's own steps are mapped to path diagnostics, not whatever the caller runs."""
    with terminating(), contextlib.ExitStack() as stack:
        with _mapped(target.shown):
            tmp = stack.enter_context(scratch_file(os.path.dirname(target.real), suffix))
            fresh = stat.S_IMODE(os.stat(tmp).st_mode)  # 0666 & ~umask, as the kernel made it
        yield tmp
        with _mapped(target.shown):
            if target.owner is not None and target.owner != _owner(tmp):
                with contextlib.suppress(OSError):  # only root may give a file away
                    os.chown(tmp, *target.owner)
            os.chmod(tmp, fresh if target.mode is None else target.mode)  # a tool may have made it 0600
            os.replace(tmp, target.real)


def _owner(path: str) -> tuple[int, int]:
    st = os.stat(path)
    return st.st_uid, st.st_gid


def _write_stream(target: _Target, chunks: Iterator[bytes] | list[bytes]) -> None:
    if target.fd in (1, 2):
        stream = sys.stdout if target.fd == 1 else sys.stderr
        stream.flush()  # text already printed goes first
        for chunk in chunks:
            stream.buffer.write(chunk)
        stream.buffer.flush()
        return
    fd = target.fd if target.fd is not None else os.open(str(target.special), os.O_WRONLY | os.O_CLOEXEC | os.O_NOCTTY)
    try:
        for chunk in chunks:
            view = memoryview(chunk)
            while view:
                view = view[os.write(fd, view) :]
    finally:
        if target.fd is None:
            os.close(fd)


# ── temporary files ───────────────────────────────────────────────────────────────────────────

_swept: set[str] = set()


def _sweep(folder: str) -> None:
    """Remove stale temporary files of dead processes in `folder` (once per folder and process)."""
    key = os.path.abspath(folder)
    if key in _swept:
        return
    _swept.add(key)
    now = time.time()
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    for entry in entries:
        m = _TEMP.match(entry.name)
        if not m or int(m[1]) == os.getpid() or _alive(int(m[1])):
            continue
        with contextlib.suppress(OSError):
            st = entry.stat(follow_symlinks=False)
            if stat.S_ISREG(st.st_mode) and now - st.st_mtime > STALE_AFTER:
                os.unlink(entry.path)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # EPERM: it exists, owned by someone else
    return True


def _remove_prefixed(folder: str, stem: str) -> None:
    with contextlib.suppress(OSError):
        for entry in os.scandir(folder):
            if entry.name.startswith(stem):
                with contextlib.suppress(OSError):
                    os.unlink(entry.path)


# ── signals ───────────────────────────────────────────────────────────────────────────────────

_CAUGHT = (signal.SIGTERM, signal.SIGHUP)
_depth = 0
_installed: list[signal.Signals] = []


def _raise_terminated(signum: int, frame: object) -> None:
    signal.signal(signum, signal.SIG_IGN)  # a second signal must not cut the clean-up short
    raise Terminated(signum)


@contextlib.contextmanager
def terminating() -> Iterator[None]:
    """While a write is in progress, SIGTERM and SIGHUP unwind instead of killing outright (only
    where they have their default action, and only in the main thread, where handlers run)."""
    global _depth
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if _depth == 0:
        for signum in _CAUGHT:
            if signal.getsignal(signum) is signal.SIG_DFL:
                signal.signal(signum, _raise_terminated)
                _installed.append(signum)
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        if _depth == 0:
            for signum in _installed:
                signal.signal(signum, signal.SIG_DFL)
            _installed.clear()


# ── diagnostics ───────────────────────────────────────────────────────────────────────────────


def _error(code: str, message: str, hint: str, path: str) -> PCGError:
    return PCGError([Diagnostic(code, message, None, hint)], Source("", "<stdout>" if path == "-" else _shorten(path)))


@contextlib.contextmanager
def _mapped(shown: str) -> Iterator[None]:
    """OSErrors of writing `shown` become its diagnostics (a reader that left is not one)."""
    try:
        yield
    except BrokenPipeError:
        raise
    except OSError as err:
        raise _path_error(shown, err) from None


def _path_error(path: str, err: OSError) -> PCGError:
    head = "cannot write standard output" if path == "-" else f"cannot write '{path}'"
    code = err.errno
    folder = os.path.dirname(path) or "."
    if code == errno.ENOENT:
        hint = f"create it first (mkdir -p {shlex.quote(folder)}), or write somewhere else"
        return _error("PCG070", f"{head}: the folder '{folder}' does not exist", hint, path)
    if code == errno.ENOTDIR:
        on_the_way = [*_parents(path), path]
        blocker = next((p for p in on_the_way if os.path.exists(p) and not os.path.isdir(p)), folder)
        return _error("PCG070", f"{head}: '{blocker}' is a file, not a folder", "check the path", path)
    if code == errno.EISDIR:
        return _error("PCG071", f"{head}: it is a folder", f"add a file name: {os.path.join(path, 'NAME')}", path)
    if code == errno.EROFS or (code in (errno.EACCES, errno.EPERM) and _read_only_fs(path)):
        return _error("PCG072", f"{head}: the file system is read-only", "write to another file system", path)
    if code in (errno.EACCES, errno.EPERM):
        hint = "write into a folder you may write to, or change its permissions"
        return _error("PCG072", f"{head}: permission denied in the folder '{folder}'", hint, path)
    if code in _FULL:
        hint = "free some space, or write elsewhere; an existing file was left as it was"
        return _error("PCG073", f"{head}: {_FULL[code]}", hint, path)
    if code == errno.ENAMETOOLONG:
        size = len(os.fsencode(os.path.basename(path)))
        message = f"cannot write '{_shorten(path)}': the name is too long ({size} bytes in its last part)"
        return _error("PCG074", message, f"use a shorter name: at most {_name_max(folder)} bytes here", path)
    return _error("PCG075", f"{head}: {err.strerror or err}", "check the path and the device", path)


_FULL = {
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "the disk quota is exhausted",
    errno.EFBIG: "the file would be larger than the file system or the process limit allows",
}


def _parents(path: str) -> list[str]:
    """The folders on the way to `path`, outermost first, spelt as the user spelt them."""
    return [str(p) for p in reversed(pathlib.PurePath(path).parents) if str(p) not in ("", ".")]


def _read_only_fs(path: str) -> bool:
    for p in (path, os.path.dirname(os.path.abspath(path))):
        with contextlib.suppress(OSError):
            return bool(os.statvfs(p).f_flag & os.ST_RDONLY)
    return False


def _name_max(folder: str) -> int:
    for p in (folder, "."):
        with contextlib.suppress(OSError, ValueError):
            return os.pathconf(p, "PC_NAME_MAX")
    return 255


def _shorten(path: str) -> str:
    return path if len(path) <= 80 else path[:60] + "…" + path[-16:]


__all__ = ["STALE_AFTER", "Terminated", "make_folders", "output_file", "scratch_file", "write_output"]
