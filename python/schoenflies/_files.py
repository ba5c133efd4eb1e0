"""The one place where schoenflies reads its TOML input files (robot files, sweep specs, design
tasks: :func:`read_toml`) and writes files (reports, logs, figures, robot files, MJCF).

Policy (``docs/cli.md``): a write never follows a symbolic link. A target that is a link, or
that lies under a link inside the output directory, is refused with a
:class:`~schoenflies.errors.ParameterError` naming it; the file is written to a temporary file
beside it and renamed over the old one, so a link planted after the check is replaced, not
written through, and a reader never sees half a file. Earlier results are replaced, and the
writer says so: :class:`OutputDir` records every file it replaced, and the command line prints
them.

Every file the package writes goes through one of three writers here: :func:`write_bytes`
(and :func:`write_text`, :func:`write_figure`), :func:`write_file` (a writer given the open
temporary file: pandas, pyarrow, numpy, MCAP) and :func:`write_via_path` (a writer that needs a
file name: matplotlib animations, Pillow): the temporary file is created by this module in the
target's directory (``O_EXCL``, or inside a fresh private directory), so neither the final
path nor the temporary one can be a link that is followed.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .errors import ParameterError

__all__ = [
    "MAX_TOML_BYTES",
    "OutputDir",
    "check_target",
    "decode_text",
    "read_toml",
    "write_bytes",
    "write_figure",
    "write_file",
    "write_text",
    "write_via_path",
]

#: Largest TOML input file read [bytes]: a robot file is ~3 kB, a sweep spec or design task
#: less; a bigger file is not one (refused before it is read or parsed).
MAX_TOML_BYTES = 1 << 20


def read_toml(path: str | os.PathLike[str], what: str) -> dict[str, Any]:
    """The TOML document of the ``what`` file (e.g. ``"robot file"``) at ``path``.

    The file must be UTF-8 (a byte-order mark is accepted) and at most
    :data:`MAX_TOML_BYTES`; anything else (unreadable, too large, a bad byte, invalid TOML) is
    a :class:`ParameterError` naming the file and, for a bad byte, its line and column."""
    if not isinstance(path, str | os.PathLike):
        raise ParameterError(
            f"the {what}'s path = {type(path).__name__} must be a file name (str or Path)",
            key="path",
            value=path,
        )
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_TOML_BYTES:
            raise ParameterError(
                f"{p}: {size / 1e6:.3g} MB is not a {what} (those are a few kB; the limit "
                f"is {MAX_TOML_BYTES // 1024} kB)",
                key=str(p),
                value=size,
            )
        with p.open("rb") as f:
            raw = f.read(MAX_TOML_BYTES + 1)
    except OSError as e:
        raise ParameterError(f"cannot read {what} {p}: {e.strerror}", key=str(p)) from None
    if len(raw) > MAX_TOML_BYTES:  # grew since stat, or a device
        raise ParameterError(f"{p}: larger than {MAX_TOML_BYTES} bytes", key=str(p))
    text = decode_text(raw, p, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ParameterError(f"{p}: not valid TOML: {e}", key=str(p)) from None


def decode_text(
    raw: bytes, path: str | os.PathLike[str], what: str, error: type[Exception] = ParameterError
) -> str:
    """``raw`` as UTF-8 text (a leading byte-order mark, as Windows editors write, is not
    content); anything else is ``error`` naming the file, the line and column of the first bad
    byte, and what the file looks like (UTF-16, binary)."""
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        start = e.start
    else:
        if "\x00" not in text:
            return text
        start = raw.index(b"\x00")  # valid UTF-8, but no text file has a NUL byte
    line = raw.count(b"\n", 0, start) + 1
    col = start - (raw.rfind(b"\n", 0, start) + 1) + 1
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff") or (b"\x00" in raw[:64] and raw[1:2] == b"\x00"):
        looks = "it looks like UTF-16: save it as UTF-8"
    elif b"\x00" in raw[:4096]:
        looks = "it looks like a binary file"
    else:
        looks = "save it as UTF-8: Latin-1 and other code pages are not read"
    raise error(
        f"{path}, line {line}, column {col}: byte 0x{raw[start]:02x} is not UTF-8 text (a "
        f"{what} is UTF-8 text; {looks})",
        key=str(path),
        value=start,
    )


def check_target(path: str | os.PathLike[str], root: str | os.PathLike[str] | None = None) -> Path:
    """``path`` as a :class:`Path` once it is known not to be (or lie under) a link.

    With ``root`` (the output directory), every component from ``root`` down to ``path``
    is checked, and ``path`` must lie inside ``root``; ``root`` itself may be a link (the user
    named it). A directory at ``path`` is refused too."""
    p = Path(path)
    if root is not None:
        r = Path(root)
        try:
            rel = p.relative_to(r)
        except ValueError:
            raise ParameterError(
                f"{p} is outside the output directory {r}", key="out", value=str(p)
            ) from None
        cur = r
        for part in rel.parts:
            if part in ("..", ""):
                raise ParameterError(f"{p} leaves the output directory {r}", key="out")
            cur = cur / part
            if cur.is_symlink():
                raise ParameterError(
                    f"{cur} is a symbolic link (to {os.readlink(cur)}); schoenflies does not "
                    "write through links: remove it or choose another output directory",
                    key="out",
                    value=str(cur),
                )
    elif p.is_symlink():
        raise ParameterError(
            f"{p} is a symbolic link (to {os.readlink(p)}); schoenflies does not write "
            "through links: remove it or write to another file",
            key="out",
            value=str(p),
        )
    if p.is_dir():
        raise ParameterError(f"{p} is a directory, not a file", key="out", value=str(p))
    return p


def _atomic(p: Path, write: Callable[[Any], None]) -> None:
    # mkstemp opens with O_CREAT | O_EXCL: the temporary name is never an existing link.
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, 0o644)
        os.replace(tmp, p)  # replaces a link itself, never its target
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_file(
    path: str | os.PathLike[str],
    write: Callable[[Any], None],
    root: str | os.PathLike[str] | None = None,
) -> bool:
    """``write(f)`` into a temporary file ``f`` (binary, open) beside ``path``, then renamed
    over it (see the module); returns whether a file was replaced. For writers that take a
    file object: ``DataFrame.to_parquet``, ``pyarrow.parquet.write_table``, ``np.savetxt``,
    the MCAP writer."""
    p = check_target(path, root)
    existed = p.exists()
    _atomic(p, write)
    return existed


def write_bytes(
    path: str | os.PathLike[str], data: bytes, root: str | os.PathLike[str] | None = None
) -> bool:
    """Write ``data`` to ``path`` safely (see the module); returns whether a file was replaced."""
    return write_file(path, lambda f: f.write(data), root)


def write_text(
    path: str | os.PathLike[str], text: str, root: str | os.PathLike[str] | None = None
) -> bool:
    """Write UTF-8 ``text`` to ``path`` safely; returns whether a file was replaced."""
    return write_bytes(path, text.encode("utf-8"), root)


def write_figure(
    path: str | os.PathLike[str],
    fig: Any,
    root: str | os.PathLike[str] | None = None,
    **savefig: Any,
) -> bool:
    """``fig.savefig`` (format from the suffix) into the temporary file, renamed over
    ``path``; returns whether a file was replaced."""
    fmt = Path(path).suffix.lstrip(".").lower() or None
    return write_file(path, lambda f: fig.savefig(f, format=fmt, **savefig), root)


def write_via_path(
    path: str | os.PathLike[str],
    write: Callable[[str], None],
    root: str | os.PathLike[str] | None = None,
) -> bool:
    """``write(name)`` for a writer that needs a file name (an animation, a GIF): the name is
    in a fresh directory (mode 0700, made here) beside ``path`` and has its suffix; the file
    written there, if it is a regular file and not a link, is renamed over ``path``. Returns
    whether a file was replaced."""
    p = check_target(path, root)
    existed = p.exists()
    tmpdir = tempfile.mkdtemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    tmp = os.path.join(tmpdir, "out" + p.suffix)
    try:
        write(tmp)
        st = os.lstat(tmp)
        if not stat.S_ISREG(st.st_mode):
            raise ParameterError(f"{p}: the writer did not produce a regular file", key="out")
        os.chmod(tmp, 0o644)
        os.replace(tmp, p)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)  # never follows a link inside
    return existed


class OutputDir:
    """An output directory: created if missing, every file written into it checked against
    links and recorded (``written``, ``replaced``)."""

    def __init__(self, root: str | os.PathLike[str]):
        self.root = Path(root)
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise ParameterError(
                f"output directory {self.root} exists and is not a directory", key="out"
            ) from None
        except OSError as e:
            raise ParameterError(
                f"cannot create output directory {self.root}: {e.strerror}", key="out"
            ) from None
        self.written: list[Path] = []
        self.replaced: list[Path] = []

    def preflight(self, names: list[str]) -> None:
        """Check every file about to be written before any work is done (a link among them
        is refused now, not after a long computation)."""
        for name in names:
            self.path(name)

    def path(self, name: str) -> Path:
        """The checked path of ``name`` in the directory (no write yet)."""
        return check_target(self.root / name, self.root)

    def _record(self, p: Path, existed: bool) -> Path:
        self.written.append(p)
        if existed:
            self.replaced.append(p)
        return p

    def bytes(self, name: str, data: bytes) -> Path:
        p = self.root / name
        return self._record(p, write_bytes(p, data, self.root))

    def text(self, name: str, text: str) -> Path:
        return self.bytes(name, text.encode("utf-8"))

    def file(self, name: str, write: Callable[[Any], None]) -> Path:
        """A file written by ``write(open binary file)`` (see :func:`write_file`)."""
        p = self.root / name
        return self._record(p, write_file(p, write, self.root))

    def figure(self, name: str, fig: Any, **savefig: Any) -> Path:
        """``fig.savefig`` into the temporary file (format from the suffix), renamed."""
        p = self.root / name
        return self._record(p, write_figure(p, fig, self.root, **savefig))

    def stream(self, name: str, write: Callable[[str], None]) -> Path:
        """A file written by ``write(temporary path)`` (see :func:`write_via_path`)."""
        p = self.root / name
        return self._record(p, write_via_path(p, write, self.root))

    def replaced_note(self) -> str | None:
        """One line naming the files replaced, or None."""
        if not self.replaced:
            return None
        names = ", ".join(p.name for p in self.replaced[:6])
        more = f" and {len(self.replaced) - 6} more" if len(self.replaced) > 6 else ""
        return f"replaced {len(self.replaced)} earlier file(s) in {self.root}: {names}{more}"
