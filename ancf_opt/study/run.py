"""Running a study: the tasks not yet finished, serially, on local workers or on Dask,
then the tables and figures as one result set (:func:`run_study`)."""
from __future__ import annotations

import json
import os
import re
import threading
import time
from contextlib import contextmanager
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from typing import Callable

from ..core.errors import BadInput
from ..output.files import ResultFolder, write_json_atomically
from . import tasks as task_list
from .plan import STUDY_FILES, Study
from .tables import draw_figures, write_tables

def _exit_with_parent(parent: int) -> None:
    """Worker initializer: end this worker when the process that started it is gone."""
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)
    threading.Thread(target=watch, daemon=True).start()


SCHEDULER_ADDRESS = re.compile(r"(?:(?:tcp|tls|ws|wss|ucx)://)?[A-Za-z0-9._\-]+:\d{1,5}")
"""A Dask scheduler address: an optional protocol, a host name or IPv4 address, a port."""
SCHEDULER_TIMEOUT_S = 10.0
"""How long to try to reach a Dask scheduler before the study is refused."""


def _is_study_folder(out: Path) -> bool:
    """Whether a non-empty ``out`` is a study's: its task folder, or the study.json a
    study wrote (its tables without their task files, as a repository ships them)."""
    if (out / "tasks").is_dir():
        return True
    try:
        document = json.loads((out / "study.json").read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(document, dict) and {"study", "designs", "rows", "wall_s"} <= set(document)


def run_study(study: Study, out: Path, workers: int = 1, scheduler: str | None = None,
              progress: Callable[[int, int, str], None] | None = None,
              figures: bool = False) -> dict:
    """Run the tasks not yet in ``out/tasks``, then write the tables (and, with
    ``figures``, workspace.png and summary.png) as one result set swapped into ``out``;
    ``scheduler`` is a Dask scheduler address or "local" (a distributed.LocalCluster of
    ``workers``). Returns study.json's document.

    The task files are written in place as they finish, so an interrupted study resumes;
    ``out`` must be new, empty or an earlier study's folder (OutputError otherwise)."""
    if workers < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    if scheduler is not None and scheduler != "local" and \
            not SCHEDULER_ADDRESS.fullmatch(scheduler):
        raise BadInput(f"--scheduler {scheduler!r}: expected 'local' or a Dask scheduler's "
                       f"address such as tcp://host:8786")
    with ResultFolder(out, STUDY_FILES, resumable=("tasks",), signature=_is_study_folder,
                      kind="study") as folder:
        names = _run_tasks(study, folder.state("tasks"), workers, scheduler, progress)
        document = write_tables(study, folder, names)
        if figures:
            draw_figures(study, document, folder)
        folder.commit()
    return document


def _run_tasks(study: Study, folder: Path, workers: int, scheduler: str | None,
               progress: Callable[[int, int, str], None] | None) -> list[str]:
    """Compute the tasks without a finished file in ``folder``; all task names."""
    tasks = task_list.study_tasks(study)
    todo = [(name, task) for name, task in tasks
            if task_list.finished(folder / f"{name}.json", task, study.actuation) is None]
    done = len(tasks) - len(todo)
    if progress is not None:
        progress(done, len(tasks), "resumed" if done else "start")

    def finish(name: str, record: dict, key: str) -> None:
        nonlocal done
        write_json_atomically(folder / f"{name}.json", {**record, "task_key": key})
        done += 1
        if progress is not None:
            progress(done, len(tasks), name)

    for name, key, record in _completed(todo, workers, scheduler):
        finish(name, record, key)
    return [name for name, _ in tasks]


def _completed(todo: list[tuple[str, tuple]], workers: int, scheduler: str | None):
    """(name, task key, record) of every task in ``todo`` as it finishes: serially in
    order, or submitted to one concurrent.futures executor (local processes, or a Dask
    cluster's ``Client.get_executor``) and taken as they complete."""
    if scheduler is None and workers == 1:
        for name, task in todo:
            yield name, task[-1], task_list.run_task(task)
        return
    with _executor(workers, scheduler) as executor:
        futures = {executor.submit(task_list.run_task, task): (name, task[-1])
                   for name, task in todo}
        for future in as_completed(futures):
            name, key = futures[future]
            yield name, key, future.result()


@contextmanager
def _executor(workers: int, scheduler: str | None):
    """A concurrent.futures executor: ``workers`` local processes (each ends with its
    parent), or a Dask scheduler's (``local``: a LocalCluster of ``workers``)."""
    if scheduler is None:
        with ProcessPoolExecutor(workers, mp_context=get_context("spawn"),
                                 initializer=_exit_with_parent,
                                 initargs=(os.getpid(),)) as pool:
            yield pool
        return
    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True) \
        if scheduler == "local" else None
    try:
        client = Client(cluster if cluster is not None else scheduler,
                        timeout=SCHEDULER_TIMEOUT_S)
    except (OSError, TimeoutError) as err:
        raise BadInput(f"--scheduler {scheduler}: cannot connect within "
                       f"{SCHEDULER_TIMEOUT_S:g} s ({type(err).__name__}: "
                       f"{str(err)[:120]})") from None
    try:
        with client:
            yield client.get_executor(pure=False)
    finally:
        if cluster is not None:
            cluster.close()
