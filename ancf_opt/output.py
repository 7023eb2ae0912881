"""Where a run's files go: nothing lost, nothing half-written, nothing outside the folder
the user named.

A run writes its whole result set into a staging folder beside the output folder and,
only when every file is written, swaps it into place; an interrupted or failed run
removes its staging folder and leaves the previous complete set untouched. The output
folder must be new, empty, or an earlier result set of ancf-opt (only its own file
names), so that the swap can never delete a user's other files. Files get the
permissions the umask gives (not mkstemp's 0600).
"""
from __future__ import annotations

import errno
import json
import os
import re
import shutil
import signal
import tempfile
import threading
from pathlib import Path
from typing import Callable

from .errors import BadInput


class OutputError(BadInput):
    """An output folder that cannot be used; the message says why (bad input, exit 2)."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """0666 less the process umask: the mode an ordinary ``open`` would give."""
    return 0o666 & ~_umask()


def write_atomically(path: Path, write: Callable[[Path], object]) -> None:
    """``write(tmp)`` into a new temporary file beside ``path``, then rename it over
    ``path``: no half-written file remains, and a symbolic link at ``path`` is replaced,
    never followed (the temporary file is created exclusively, with the path's suffix so
    that writers that go by it, such as savefig, see it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json_atomically(path: Path, document: dict) -> None:
    """Write JSON through a temporary file and rename, so no half-written file remains."""
    def dump(tmp: Path) -> None:
        with tmp.open("w") as f:
            json.dump(document, f, indent=1, allow_nan=False)
    write_atomically(path, dump)


def prepare_study_folder(out: Path, own_files: tuple[str, ...], marker: str) -> None:
    """A study writes into ``out`` in place (its task files let an interrupted study
    resume), so ``out`` must be new, empty, or an earlier study's folder: nothing but its
    own names, no symbolic link inside it, and its ``marker`` (the task folder) or the
    study.json it wrote present.
    A user's folder that happens to hold a study.csv is refused, not overwritten. The
    folder and its ``marker`` are made and a file is written in it now, before any work:
    OutputError naming --out where that fails."""
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out}: exists and is not a folder")
    try:
        entries = list(out.iterdir()) if out.is_dir() else []
    except OSError as err:
        raise OutputError(f"--out {out}: cannot be read: {err.strerror or err}") from None
    if entries:
        _check_earlier_study(out, entries, own_files, marker)
    try:
        (out / marker).mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out / marker):
            pass
    except OSError as err:
        raise OutputError(f"--out {out}: cannot write there: {err.strerror or err}") from None


def _check_earlier_study(out: Path, entries: list[Path], own_files: tuple[str, ...],
                         marker: str) -> None:
    links = sorted(p.name for p in entries if p.is_symlink())
    foreign = sorted(p.name for p in entries if p.name not in own_files)
    if links:
        raise OutputError(f"--out {out}: holds symbolic links ({', '.join(links[:3])}); a "
                          f"study writes only its own files, choose a new or empty folder")
    if foreign or not ((out / marker).is_dir() or _is_study_document(out / "study.json")):
        shown = foreign or sorted(p.name for p in entries)
        raise OutputError(f"--out {out}: holds files that are not an ancf-opt study "
                          f"({', '.join(shown[:3])}{', ...' if len(shown) > 3 else ''}); "
                          f"choose a new or empty folder")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _sweep_leftovers(out: Path) -> None:
    """Tidy what runs on ``out`` that were killed (SIGKILL, a power cut) left beside it,
    named with their process id and touched only when that process is gone, so that a
    concurrent run keeps its own: a staging folder is removed; a previous set is the
    complete set of a run killed between the swap's two renames, so it is put back as
    ``out`` where ``out`` is missing, and removed otherwise."""
    pattern = re.compile(rf"\.{re.escape(out.name)}\.(partial|previous)-(\d+)(?:-.*)?")
    for path in sorted(out.parent.iterdir()):
        match = pattern.fullmatch(path.name)
        if not (match and path.is_dir() and not path.is_symlink()
                and not _alive(int(match.group(2)))):
            continue
        if match.group(1) == "previous" and not out.exists():
            os.rename(path, out)
        else:
            shutil.rmtree(path, ignore_errors=True)


def _is_study_document(path: Path) -> bool:
    """Whether ``path`` is a study.json that a study wrote (its tables without their task
    files, as a repository ships them)."""
    try:
        document = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(document, dict) and {"study", "designs", "rows", "wall_s"} <= set(document)


SWAP_ROUNDS = 5
"""Times a swap retries when concurrent runs on one --out interleave with it."""


class ResultFolder:
    """A result set being written: ``path(name)`` inside a staging folder, ``commit()``
    swaps it into ``out``. Use as a context manager: leaving it without ``commit``
    (an exception, Ctrl-C) removes the staging folder."""

    def __init__(self, out: Path, own_files: tuple[str, ...]):
        out = Path(out)
        if out.is_symlink():
            # Write where the link points: the swap would replace the link itself with a
            # folder and leave the old set, a link, beside it.
            if not out.exists():
                raise OutputError(f"--out {out}: a symbolic link to nothing")
            out = out.resolve()
        self.out = out
        self.own_files = own_files
        self._check_target()
        try:
            self.out.parent.mkdir(parents=True, exist_ok=True)
            _sweep_leftovers(self.out)
            self.staging = Path(tempfile.mkdtemp(
                dir=self.out.parent, prefix=f".{self.out.name}.partial-{os.getpid()}-"))
            os.chmod(self.staging, 0o777 & ~_umask())   # mkdtemp makes it 0700
        except OSError as err:
            raise OutputError(f"--out {self.out}: cannot write there: "
                              f"{err.strerror or err}") from None
        self.committed = False

    def _check_target(self) -> None:
        out = self.out
        if out.exists() and not out.is_dir():
            raise OutputError(f"--out {out}: exists and is not a folder")
        foreign = self._foreign()
        if foreign:
            raise OutputError(
                f"--out {out}: holds files that are not an ancf-opt result set "
                f"({', '.join(foreign[:3])}{', ...' if len(foreign) > 3 else ''}); "
                f"choose a new or empty folder")

    def _foreign(self) -> list[str]:
        """Names in the output folder that are not this result set's."""
        if not self.out.is_dir():
            return []
        return sorted(p.name for p in self.out.iterdir() if p.name not in self.own_files)

    def path(self, name: str) -> Path:
        if name not in self.own_files:
            raise ValueError(f"{name}: not a file of this result set")
        return self.staging / name

    def commit(self) -> None:
        """Swap the staging folder into place, so the folder holds the old set or the new
        one. Ctrl-C and SIGTERM are ignored during the two renames, and Ctrl-C after them:
        the run is finished (the caller restores the SIGINT handler), and a Ctrl-C then
        must not report an interrupted run over the new set. Dispositions, not a signal
        mask: a signal sent to the process lands on any of its threads (BLAS, CasADi),
        where this thread's mask does not hold it."""
        foreign = self._foreign()
        if foreign:
            # Someone wrote into the folder while the run went on: the swap would delete it.
            kept = self.out.parent / f"{self.out.name}.new-{os.getpid()}"
            os.rename(self.staging, kept)
            self.committed = True
            raise OutputError(f"--out {self.out}: {', '.join(foreign[:3])} appeared there "
                              f"during the run; the folder is left as it is and the new "
                              f"result set is in {kept}")
        main_thread = threading.current_thread() is threading.main_thread()
        if main_thread:
            interrupt = signal.signal(signal.SIGINT, signal.SIG_IGN)
            terminate = signal.signal(signal.SIGTERM, signal.SIG_IGN)
        replaced: list[Path] = []
        try:
            replaced = self._swap()
            self.committed = True
        finally:
            if main_thread:
                signal.signal(signal.SIGTERM, terminate)
                if not self.committed:
                    signal.signal(signal.SIGINT, interrupt)
        for folder in replaced:
            shutil.rmtree(folder, ignore_errors=True)

    def _swap(self) -> list[Path]:
        """Move the current set aside and the staged one in; the folders that now hold
        replaced sets, for the caller to remove once the swap is done. Another run on the
        same --out may swap between the two renames: its set is then moved aside in turn
        (the last run to swap wins, with a whole set), for a bounded number of rounds."""
        replaced = []
        for round_ in range(SWAP_ROUNDS):
            aside = self.out.parent / f".{self.out.name}.previous-{os.getpid()}-{round_}"
            try:
                os.rename(self.out, aside)
                replaced.append(aside)
            except FileNotFoundError:
                pass   # no set yet, or another run has just moved it aside
            try:
                os.rename(self.staging, self.out)
                return replaced
            except OSError as err:
                if err.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                    raise
                # Another run's set arrived between the renames: move it aside too.
        raise OutputError(f"--out {self.out}: other runs kept swapping sets into it; the "
                          f"new set is left in {self.staging}")

    def __enter__(self) -> "ResultFolder":
        return self

    def __exit__(self, *exc) -> None:
        if not self.committed:
            shutil.rmtree(self.staging, ignore_errors=True)
