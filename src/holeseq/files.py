"""Output files that never clobber: checked before any work, staged beside their targets,
renamed into place together, and removed on every way out.

Rules (each refusal is an `InputError`, CLI exit code 2, before anything is read or computed):

- no output is an input or another output: resolved real paths and, for files that exist,
  (device, inode) are compared, so ``./x``, ``../d/x``, symlinks and hard links are caught;
- an output that is a symlink is written through to its target (the rename happens in the
  target's folder); a directory, FIFO, socket or device is refused, except ``/dev/null`` (written
  to directly) and ``-`` (standard output);
- an existing output keeps its permission bits; a new one gets ``0666 & ~umask`` (as ``cp``);
  a read-only existing output is refused unless ``force``;
- every output's folder must exist and be writable;
- `OutputSet.stage` writes a temporary file beside each target, `OutputSet.commit` renames them
  all at the end, `OutputSet.discard` (also on an exception or signal inside ``with``) removes
  what was staged: all outputs or none.
"""

from __future__ import annotations

import os
import stat
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from holeseq.errors import HoleseqError, InputError

__all__ = ["OutputSet", "atomic_write", "check_distinct", "read_input"]

STDOUT = "-"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _identity(path: Path) -> tuple:
    """What makes two names the same file: its real path, and (device, inode) if it exists."""
    real = os.path.realpath(path)
    try:
        st = os.stat(real)
        return (real, (st.st_dev, st.st_ino))
    except OSError:
        return (real, None)


def _same(a: tuple, b: tuple) -> bool:
    return a[0] == b[0] or (a[1] is not None and a[1] == b[1])


def check_distinct(inputs: dict[str, str | Path | None], outputs: dict[str, str | Path | None]):
    """`InputError` where an output names an input or another output (see the module text)."""
    ins = {k: _identity(Path(v)) for k, v in inputs.items() if v not in (None, STDOUT)}
    seen: dict[str, tuple] = {}
    for name, v in outputs.items():
        if v is None or str(v) in (STDOUT, os.devnull):
            continue
        ident = _identity(Path(v))
        for k, other in ins.items():
            if _same(ident, other):
                raise InputError(f"{name} {str(v)!r} is the {k}: refusing to overwrite the {k}")
        for k, other in seen.items():
            if _same(ident, other):
                raise InputError(f"{name} {str(v)!r} is the same file as {k}")
        seen[name] = ident


@dataclass
class _Target:
    option: str
    given: str
    path: Path | None  # the file to replace (symlinks resolved); None for stdout / /dev/null
    mode: int  # permission bits for the new file
    direct: str | None = None  # "stdout" or "devnull"
    tmp: Path | None = None


def _target(option: str, value: str | Path, force: bool) -> _Target:
    given = str(value)
    if given == "":
        raise InputError(f"{option}: the file name is empty")
    if given == STDOUT:
        return _Target(option, given, None, 0, direct="stdout")
    real = Path(os.path.realpath(given))
    if os.path.exists(os.devnull) and real == Path(os.path.realpath(os.devnull)):
        return _Target(option, given, None, 0, direct="devnull")
    try:
        st = os.stat(real)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise InputError(f"{option} {given!r}: cannot use it ({exc.strerror})") from None
    if st is not None:
        kind = st.st_mode
        if stat.S_ISDIR(kind):
            raise InputError(f"{option} {given!r} is a directory")
        if not stat.S_ISREG(kind):
            what = "a FIFO" if stat.S_ISFIFO(kind) else "a device or socket"
            raise InputError(f"{option} {given!r} is {what}, not a file: refusing to replace it")
        mode = stat.S_IMODE(kind)
        if not force and not (mode & 0o222 and os.access(real, os.W_OK)):
            raise InputError(f"{option} {given!r} is read-only: refusing to replace it (--force)")
    else:
        mode = 0o666 & ~_umask()
    folder = real.parent
    if not folder.is_dir():
        raise InputError(f"{option} {given!r}: the folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{option} {given!r}: the folder {str(folder)!r} is not writable")
    return _Target(option, given, real, mode)


@dataclass
class OutputSet:
    """The outputs of one command (option name -> path), checked on creation.

    Use as a context manager: staged files are removed unless `commit` ran.
    """

    outputs: dict[str, str | Path | None]
    inputs: dict[str, str | Path | None] = field(default_factory=dict)
    force: bool = False
    targets: dict[str, _Target] = field(init=False, default_factory=dict)
    committed: bool = field(init=False, default=False)
    direct: dict = field(init=False, default_factory=dict)  # option -> (data, encoding)

    def __post_init__(self) -> None:
        check_distinct(self.inputs, self.outputs)
        stdout = [k for k, v in self.outputs.items() if v is not None and str(v) == STDOUT]
        if len(stdout) > 1:
            raise InputError(f"{' and '.join(stdout)} both name standard output")
        for name, v in self.outputs.items():
            if v is not None:
                self.targets[name] = _target(name, v, self.force)

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, *exc) -> None:
        if not self.committed:
            self.discard()

    def stage(self, option: str, data: str | bytes, encoding: str = "utf-8") -> None:
        """Write ``data`` for output ``option`` to a temporary file beside its target."""
        t = self.targets[option]
        if t.direct is not None:  # stdout or /dev/null: written at commit
            self.direct[option] = (data, encoding)
            return
        raw = data.encode(encoding) if isinstance(data, str) else data
        fd, tmp = tempfile.mkstemp(prefix=f".{t.path.name}.", suffix=".tmp", dir=t.path.parent)
        t.tmp = Path(tmp)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(raw)
                f.flush()
                os.fsync(f.fileno())
            os.chmod(tmp, t.mode)
        except OSError as exc:
            self.discard()
            raise InputError(f"{option} {t.given!r}: cannot write ({exc.strerror})") from None

    def commit(self) -> None:
        """Rename every staged file into place (and write the direct ones)."""
        for option, (data, encoding) in self.direct.items():
            raw = data.encode(encoding) if isinstance(data, str) else data
            if self.targets[option].direct == "stdout":
                sys.stdout.flush()
                sys.stdout.buffer.write(raw)
                sys.stdout.flush()
            else:
                with open(os.devnull, "wb") as f:
                    f.write(raw)
        for t in self.targets.values():
            if t.tmp is not None:
                os.replace(t.tmp, t.path)
                t.tmp = None
        self.committed = True

    def discard(self) -> None:
        """Remove every staged temporary file."""
        for t in self.targets.values():
            if t.tmp is not None:
                t.tmp.unlink(missing_ok=True)
                t.tmp = None


def atomic_write(path: str | Path, text: str | bytes, encoding: str = "utf-8", *,
                 force: bool = False) -> None:  # fmt: skip
    """Write one file by the rules of `OutputSet`: through a symlink to its target, a special
    file refused (``/dev/null`` and ``-`` written to directly), the mode of a file replaced
    kept, a read-only file refused unless ``force``, a temporary file and a rename so a reader
    never sees a partial file."""
    with OutputSet({"output": path}, force=force) as out:
        out.stage("output", text, encoding)
        out.commit()


def read_input(path: str | Path, what: str = "", error: type[HoleseqError] = InputError) -> bytes:
    """The bytes of an input file, or one-line ``error``: "<what> not found", "cannot read
    <what> (<reason>)" (``what`` empty: "file not found", "cannot read (<reason>)")."""
    p = Path(path)
    try:
        return p.read_bytes()
    except FileNotFoundError:
        raise error(f"{what or 'file'} not found", path=p) from None
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise error(f"cannot read {what + ' ' if what else ''}({reason})", path=p) from None
