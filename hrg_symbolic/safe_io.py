"""The one guarded writer: every file ``hrg`` writes goes through this module.

Rules, checked for every target before anything is written:

* **never into or through an input**: a target that is, or links to, a file
  this process has read as an input (same device and inode, so hard links and
  symbolic links are both caught) is refused, even with ``force``;
* **never through a symbolic link**: a target that is a symlink is refused
  (it is never followed, whatever it points to);
* only regular files are replaced: a directory, FIFO or device at the target
  is refused;
* **never over an existing file without** ``force`` (``--force`` on the
  command line);
* the data go to a temporary file in the target's directory, which is then
  renamed over the target (``os.replace``; without ``force`` a hard link,
  which fails if the name appeared meanwhile) -- an interrupted write leaves
  no half-written file, and replacing a name never writes into the inode the
  name had, so other hard links to it keep their content.

Inputs are registered with ``register_input`` (``recording.load_recording``
does it for every recording it reads).  Refusals raise ``UnsafeWriteError``
(a ``ValueError``), whose message is one line naming the target.

>>> import os, tempfile
>>> d = tempfile.mkdtemp()
>>> src = os.path.join(d, "run.csv")
>>> write_text(src, "data\\n")
>>> register_input(src)
>>> os.link(src, os.path.join(d, "h.json"))
>>> write_text(os.path.join(d, "h.json"), "{}", force=True)  # doctest: +ELLIPSIS
Traceback (most recent call last):
    ...
hrg_symbolic.safe_io.UnsafeWriteError: ...h.json: is the input ...run.csv (same file); refusing to overwrite it
>>> write_text(os.path.join(d, "out.txt"), "a")
>>> write_text(os.path.join(d, "out.txt"), "b")  # doctest: +ELLIPSIS
Traceback (most recent call last):
    ...
hrg_symbolic.safe_io.UnsafeWriteError: ...out.txt: exists; not overwritten (use --force)
>>> import shutil; shutil.rmtree(d); forget_inputs()
"""
from __future__ import annotations

import contextlib
import io
import os
import stat
import tempfile

__all__ = ["UnsafeWriteError", "register_input", "forget_inputs", "is_input", "check_target",
           "open_atomic", "write_text", "write_bytes", "ensure_dir", "require_regular_file"]


class UnsafeWriteError(ValueError):
    """A write that would harm an input or an existing file: one-line message."""


# (st_dev, st_ino) -> path as given, for every input read by this process
_INPUTS: dict = {}


def register_input(path) -> None:
    """Remember ``path`` (the file it resolves to) as an input: never written."""
    path = os.fspath(path)
    try:
        st = os.stat(path)
    except OSError:
        return
    _INPUTS[(st.st_dev, st.st_ino)] = path


def forget_inputs() -> None:
    """Clear the input registry (tests)."""
    _INPUTS.clear()


def is_input(path) -> str | None:
    """The registered input that ``path`` is or links to, or None."""
    for follow in (False, True):
        try:
            st = os.stat(path, follow_symlinks=follow)
        except OSError:
            continue
        hit = _INPUTS.get((st.st_dev, st.st_ino))
        if hit is not None:
            return hit
    return None


def require_regular_file(path, what="an input"):
    """Refuse a FIFO, device, socket or directory *before* opening it (a FIFO would block).

    Returns the ``os.stat`` result; raises ``ValueError`` with a one-line
    message ``<path>: is a FIFO ...`` otherwise (``OSError`` when it cannot be
    read at all).
    """
    st = os.stat(path)          # follows a symlink: the file it points to must be regular
    if not stat.S_ISREG(st.st_mode):
        kind = ("a directory" if stat.S_ISDIR(st.st_mode) else
                "a FIFO (named pipe)" if stat.S_ISFIFO(st.st_mode) else
                "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise ValueError(f"{os.fspath(path)}: is {kind}, not a regular file; refusing to read "
                         f"it as {what}")
    return st


def check_target(path, force: bool = False) -> None:
    """Refuse ``path`` as a write target by the rules of the module docstring."""
    path = os.fspath(path)
    hit = is_input(path)
    if hit is not None:
        raise UnsafeWriteError(f"{path}: is the input {hit} (same file); refusing to overwrite it")
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        parent = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(parent):
            raise UnsafeWriteError(f"{path}: directory {parent} does not exist") from None
        return
    if stat.S_ISLNK(st.st_mode):
        raise UnsafeWriteError(f"{path}: is a symbolic link; refusing to write through it")
    if stat.S_ISDIR(st.st_mode):
        raise UnsafeWriteError(f"{path}: is a directory")
    if not stat.S_ISREG(st.st_mode):
        raise UnsafeWriteError(f"{path}: is not a regular file (FIFO or device); refusing "
                               "to write")
    if not force:
        raise UnsafeWriteError(f"{path}: exists; not overwritten (use --force)")


def _new_file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def open_atomic(path, force: bool = False, *, binary: bool = False):
    """Context manager: a file object whose content replaces ``path`` on success.

    The target is checked (``check_target``) before and again just before the
    rename; on an exception the temporary file is removed and ``path`` is
    untouched.

    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> with open_atomic(os.path.join(d, "a.txt")) as fh:
    ...     _ = fh.write("hello")
    >>> open(os.path.join(d, "a.txt")).read()
    'hello'
    >>> import shutil; shutil.rmtree(d)
    """
    path = os.fspath(path)
    check_target(path, force)
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".hrg-", suffix=".tmp", dir=directory)
    try:
        raw = os.fdopen(fd, "wb")
        fh = raw if binary else io.TextIOWrapper(raw, encoding="utf-8", newline="\n")
        with fh:
            yield fh
        check_target(path, force)
        os.chmod(tmp, _new_file_mode())
        if force:
            os.replace(tmp, path)
        else:
            try:
                os.link(tmp, path)       # atomic create: fails if the name exists now
            except FileExistsError:
                raise UnsafeWriteError(f"{path}: exists; not overwritten (use --force)") \
                    from None
            except OSError:              # a file system without hard links
                check_target(path, force)
                os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def write_text(path, text: str, force: bool = False) -> None:
    """Write ``text`` (UTF-8) to ``path`` through the guard."""
    with open_atomic(path, force) as fh:
        fh.write(text)


def write_bytes(path, data: bytes, force: bool = False) -> None:
    """Write ``data`` to ``path`` through the guard."""
    with open_atomic(path, force, binary=True) as fh:
        fh.write(data)


def ensure_dir(path) -> str:
    """Create directory ``path`` if needed; refuse when it exists as something else."""
    path = os.fspath(path)
    if os.path.lexists(path) and not os.path.isdir(path):
        raise UnsafeWriteError(f"{path}: exists and is not a directory")
    if is_input(path) is not None:
        raise UnsafeWriteError(f"{path}: is an input file")
    os.makedirs(path, exist_ok=True)
    return path
