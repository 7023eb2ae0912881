"""Where a run's files go: nothing lost, nothing half-written, nothing outside the folder
the user named. One writer for every command (solve, study, bench).

A run writes its whole result set into a staging folder beside the output folder and,
only when every file is written, swaps it into place; an interrupted or failed run
removes its staging folder and leaves the previous complete set untouched. The output
folder must be new, empty, or an earlier result set of the same kind (only its own
names, no symbolic link), so that the swap can never delete a user's other files, and
a file that appears in it during the run stops the swap. Files get the permissions the
umask gives (not mkstemp's 0600). A full disk is an OutputError naming the file.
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

from ..core.errors import BadInput
from ..core.interrupts import STOP_SIGNALS


class OutputError(BadInput):
    """An output folder that cannot be used; the message says why (bad input, exit 2)."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """0666 less the process umask: the mode an ordinary ``open`` would give."""
    return 0o666 & ~_umask()


DISK_FULL = (errno.ENOSPC, errno.EDQUOT)
"""The errors of a disk (or a quota) that is full: a cause to name, not a bug."""


def disk_full(err: BaseException, path: Path) -> OutputError | None:
    """The OutputError naming ``path`` for an OSError of a full disk, else None."""
    if isinstance(err, OSError) and err.errno in DISK_FULL:
        return OutputError(f"{path}: cannot be written: {os.strerror(err.errno)}; free some "
                           f"space (the previous result set is kept)")
    return None


def write_atomically(path: Path, write: Callable[[Path], object]) -> None:
    """``write(tmp)`` into a new temporary file beside ``path``, then rename it over
    ``path``: no half-written file remains, and a symbolic link at ``path`` is replaced,
    never followed (the temporary file is created exclusively, with the path's suffix so
    that writers that go by it, such as savefig, see it). A full disk raises OutputError
    naming ``path``."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                                   suffix=path.suffix)
        os.close(fd)
        write(Path(tmp))
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException as err:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        full = disk_full(err, path)
        if full is not None:
            raise full from None
        raise


def write_json_atomically(path: Path, document: dict) -> None:
    """Write JSON through a temporary file and rename, so no half-written file remains."""
    def dump(tmp: Path) -> None:
        with tmp.open("w") as f:
            json.dump(document, f, indent=1, allow_nan=False)
    write_atomically(path, dump)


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


SWAP_ROUNDS = 5
"""Times a swap retries when concurrent runs on one --out interleave with it."""


class ResultFolder:
    """A result set being written: ``path(name)`` inside a staging folder, ``commit()``
    swaps it into ``out``. Use as a context manager: leaving it without ``commit``
    (an exception, Ctrl-C) removes the staging folder.

    ``own_files``: the names of the set (files, or folders such as a study's tasks).
    ``carried``: own names kept from the previous set when this run does not write them
    (another benchmark suite's report; a study's task files), linked into the new set.
    ``resumable``: own folders written in place in ``out`` while the run goes on, so an
    interrupted run can resume (a study's task files); see :meth:`state`.
    ``signature``: for a kind whose names a user's folder might share (study.csv), a test
    that a non-empty folder was written by such a run; None: its names suffice.
    ``kind``: what the set is called in messages ("result set", "study")."""

    def __init__(self, out: Path, own_files: tuple[str, ...], carried: tuple[str, ...] = (),
                 resumable: tuple[str, ...] = (),
                 signature: Callable[[Path], bool] | None = None, kind: str = "result set"):
        if not set(carried) | set(resumable) <= set(own_files):
            raise ValueError("carried and resumable names must be own files")
        self.own_files = own_files
        self.carried = tuple(dict.fromkeys(carried + resumable))
        self.resumable = resumable
        self.kind = kind
        out = Path(out)
        try:
            if out.is_symlink():
                # Write where the link points: the swap would replace the link itself
                # with a folder and leave the old set, a link, beside it.
                if not out.exists():
                    raise OutputError(f"--out {out}: a symbolic link to nothing")
                out = out.resolve()
            self.out = out
            self._check_target(signature)
        except OSError as err:
            # A path the OS refuses (too long, a component not a folder), found before
            # any solving.
            raise OutputError(f"--out {_shown(out)}: cannot be used: "
                              f"{err.strerror or err}") from None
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

    def _check_target(self, signature: Callable[[Path], bool] | None) -> None:
        out = self.out
        if out.exists() and not out.is_dir():
            raise OutputError(f"--out {out}: exists and is not a folder")
        try:
            entries = list(out.iterdir()) if out.is_dir() else []
        except OSError as err:
            raise OutputError(f"--out {out}: cannot be read: {err.strerror or err}") from None
        links = sorted(p.name for p in entries if p.is_symlink())
        if links:
            # ancf-opt writes no links: one in the folder was planted, and a run that
            # wrote through it would write outside --out.
            raise OutputError(f"--out {out}: holds symbolic links ({', '.join(links[:3])}); "
                              f"choose a new or empty folder")
        foreign = self._foreign()
        if foreign or (entries and signature is not None and not signature(out)):
            shown = foreign or sorted(p.name for p in entries)
            raise OutputError(
                f"--out {out}: holds files that are not an ancf-opt {self.kind} "
                f"({', '.join(shown[:3])}{', ...' if len(shown) > 3 else ''}); "
                f"choose a new or empty folder")

    def _foreign(self) -> list[str]:
        """Names in the output folder that are not this result set's."""
        if not self.out.is_dir():
            return []
        return sorted(p.name for p in self.out.iterdir() if p.name not in self.own_files)

    def path(self, name: str) -> Path:
        """Where the set's file ``name`` is written (in the staging folder)."""
        if name not in self.own_files:
            raise ValueError(f"{name}: not a file of this result set")
        return self.staging / name

    def state(self, name: str) -> Path:
        """The folder ``out/name`` of a resumable name, made and checked writable now,
        before any work: files written there stay when the run is interrupted (write
        them with :func:`write_atomically`), and go into the new set at the swap."""
        if name not in self.resumable:
            raise ValueError(f"{name}: not a resumable folder of this result set")
        folder = self.out / name
        if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
            raise OutputError(f"--out {self.out}: {name} is not a folder")
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=folder):
                pass
        except OSError as err:
            raise OutputError(f"--out {self.out}: cannot write there: "
                              f"{err.strerror or err}") from None
        return folder

    def _carry(self) -> None:
        """Link the carried names of the current set that this run did not write into the
        staging folder (hard links: no copy, and the current set stays whole)."""
        for name in self.carried:
            source, target = self.out / name, self.staging / name
            if target.exists() or not source.exists() or source.is_symlink():
                continue
            if source.is_dir():
                shutil.copytree(source, target, copy_function=_link_or_copy, symlinks=True)
            else:
                _link_or_copy(source, target)

    def commit(self) -> None:
        """Swap the staging folder into place, so the folder holds the old set or the new
        one. Ctrl-C and SIGTERM are ignored during the two renames and after them: the run
        is finished (the caller restores the handlers), and either then must not report
        an interrupted run over the new set. Dispositions, not a signal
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
        self._carry()
        main_thread = threading.current_thread() is threading.main_thread()
        if main_thread:
            handlers = {number: signal.signal(number, signal.SIG_IGN)
                        for number in STOP_SIGNALS}
        replaced: list[Path] = []
        try:
            replaced = self._swap()
            self.committed = True
        except OSError as err:
            # A folder the OS will not let us replace (read-only, on another device):
            # the previous set stays where it was, the staged one is removed on exit.
            raise OutputError(f"--out {_shown(self.out)}: cannot replace the {self.kind} "
                              f"there: {err.strerror or err}; the previous one is kept as "
                              f"it was") from None
        finally:
            if main_thread and not self.committed:
                for number, handler in handlers.items():
                    signal.signal(number, handler)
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
                    if replaced and not self.out.exists():
                        os.rename(replaced[-1], self.out)   # the previous set back
                    raise
                # Another run's set arrived between the renames: move it aside too.
        raise OutputError(f"--out {self.out}: other runs kept swapping sets into it; the "
                          f"new set is left in {self.staging}")

    def __enter__(self) -> "ResultFolder":
        return self

    def __exit__(self, kind, error, trace) -> None:
        if not self.committed:
            shutil.rmtree(self.staging, ignore_errors=True)
        full = disk_full(error, self.out) if error is not None else None
        if full is not None:
            raise full from None


def _shown(path: Path, limit: int = 120) -> str:
    """A path for a message, its middle elided past ``limit`` characters."""
    text = str(path)
    return text if len(text) <= limit else f"{text[:60]}...{text[-50:]}"


def _link_or_copy(source, target) -> None:
    try:
        os.link(source, target)
    except OSError:   # a file system without hard links
        shutil.copy2(source, target)
