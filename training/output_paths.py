"""Where the `mg` command writes: every output path checked before any work, every file
written through a temporary file renamed into place.

A file path is refused when it is a symbolic link (mg writes through no link), a folder, not
a regular file (`/dev/full`), or lies under a file or in a folder that cannot be written (a
probe file is created and removed in the nearest existing folder: permissions alone do not
tell, for root or on a read-only mount). A folder path is refused when it is a file or cannot
be written. The argparse types `output_file` and `output_folder` check at parse time;
`check_file` and `check_folder` check paths derived later (a figure folder beside `--json`).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from mg_envs.errors import UsageError


def _writable_folder(folder: Path, path: Path, what: str) -> None:
    """UsageError (about `what` at `path`) unless the nearest existing folder at or above
    `folder` takes a new file."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise UsageError(f"{what} {str(path)!r}: {str(existing)!r} is a file, not a folder")
    try:
        handle, probe = tempfile.mkstemp(dir=existing, prefix=".mg-probe-")
        os.close(handle)
        os.unlink(probe)
    except OSError as error:
        raise UsageError(f"{what} {str(path)!r}: cannot write in {str(existing)!r} ({error.strerror})") from None


def check_file(path: str | Path, what: str) -> Path:
    """`path` if a file can be written there (module docstring), else UsageError naming `what`."""
    path = Path(path)
    if path.is_symlink():
        raise UsageError(f"{what} {str(path)!r} is a symbolic link: mg writes no file through a link")
    if path.is_dir():
        raise UsageError(f"{what} {str(path)!r} is a folder, not a file")
    if path.exists() and not path.is_file():
        raise UsageError(f"{what} {str(path)!r} is not a regular file")
    _writable_folder(path.parent, path, what)
    return path


def check_folder(path: str | Path, what: str) -> Path:
    """`path` if it is, or can be made, a folder that takes files; else UsageError naming `what`."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{what} {str(path)!r} is a file, not a folder")
    _writable_folder(path, path, what)
    return path


def _argparse_type(check: Callable[[str, str], Path]) -> Callable[[str], str]:
    def parse(text: str) -> str:
        try:
            check(text, "the path")
        except UsageError as error:
            raise argparse.ArgumentTypeError(str(error)) from None
        return text

    return parse


output_file = _argparse_type(check_file)
output_folder = _argparse_type(check_folder)


def add_json_option(parser: argparse.ArgumentParser) -> None:
    """The `--json PATH` option every experiment and benchmark takes, checked as an output file."""
    parser.add_argument("--json", type=output_file, default=None, metavar="PATH", help="write the result document here")


def results_folder(out: str | None, json_path: str | None, default: str) -> Path:
    """An experiment's figure folder: `--out`, else `--json`'s path without .json, else
    `default`; checked."""
    return check_folder(out or (Path(json_path).with_suffix("") if json_path else default), "--out")


def write_atomically(path: str | Path, write: Callable[[Path], None]) -> None:
    """`write(temporary)` into a temporary file beside `path` (same suffix), renamed onto `path`:
    a link at `path` is replaced, never written through, and a failed write leaves no half file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=path.suffix)
    os.close(handle)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temporary, 0o666 & ~umask)  # as a file opened for writing would be, not mkstemp's 0600
    try:
        write(Path(temporary))
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
