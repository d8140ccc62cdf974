"""A study as a list of solves: run what is missing, append rows as they finish.

A study directory holds ``study.json`` (what the study is: its task, seed, trials,
conditions, settings and limits), ``trials.jsonl`` (one row per finished solve, appended
and flushed as each one finishes), side files of the task (``worlds.jsonl``,
``plans.jsonl``), then ``summary.json`` and the figures. Everything after
``study.json`` is rebuilt from the rows, so an interrupted study (Ctrl-C, SIGTERM, a
kill) leaves a directory that ``--resume`` completes and ``summarize`` reads.

A task module provides ``calls(manifest) -> [(key, executors.Call)]`` (key
``(trial, condition)``, in study order), ``record(manifest, key, outcome) ->
(row, extras)`` (``extras``: ``{side file name: record}``) and
``write_outputs(directory, manifest, rows) -> None``.
"""

import json
import os
from pathlib import Path
import signal

from tqdm import tqdm

from shared_autonomy_planner.errors import InputError

MANIFEST = 'study.json'
TRIALS = 'trials.jsonl'


class StudyInterruptedError(Exception):
    """SIGTERM or SIGINT arrived while the study ran."""


def row_key(row: dict) -> tuple:
    """The identity of a row within its study: trial and condition."""
    return (int(row['trial']), str(row['condition']))


def read_jsonl(path: Path, repair: bool = False) -> list[dict]:
    """The complete lines of a JSON-lines file; a last line cut short by a kill is
    dropped (and, with ``repair``, cut from the file so that appends stay whole)."""
    if not path.exists():
        return []
    data = path.read_bytes()
    end = data.rfind(b'\n') + 1
    if repair and end < len(data):
        with path.open('r+b') as stream:
            stream.truncate(end)
    items = []
    for number, line in enumerate(data[:end].splitlines(), 1):
        if not line.strip():
            continue
        try:
            items.append(json.loads(line))
        except json.JSONDecodeError:
            raise InputError(f'{path}:{number}: not a JSON row') from None
    return items


def append_line(stream, item: dict) -> None:
    """One whole line, flushed to the file system."""
    stream.write(json.dumps(item) + '\n')
    stream.flush()
    os.fsync(stream.fileno())


def read_manifest(directory: Path) -> dict:
    """``study.json`` of a study directory."""
    path = Path(directory) / MANIFEST
    if not path.exists():
        raise InputError(f'{directory}: not a study directory (no {MANIFEST})')
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise InputError(f'{path}: not JSON ({error})') from None


def sorted_rows(rows: list[dict], keys: list[tuple]) -> list[dict]:
    """``rows`` in study order (the order of ``keys``), whatever order they finished in;
    one row per key (the first)."""
    position = {key: index for index, key in enumerate(keys)}
    unique = {}
    for row in rows:
        unique.setdefault(row_key(row), row)
    return sorted(unique.values(), key=lambda row: position.get(row_key(row), len(position)))


def _raise_interrupted(signum, frame):
    raise StudyInterruptedError(signal.Signals(signum).name)


def run_study(task, manifest: dict, directory: Path, executor,
              progress: bool = True) -> tuple[int, str]:
    """Run the solves of ``manifest`` missing from ``directory``; write the outputs.

    Returns 0 when every solve has a row, 130 when interrupted (the outputs are written
    from the rows there are), and a line that says where the results are.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    (directory / MANIFEST).write_text(json.dumps(manifest, indent=2) + '\n')
    planned = task.calls(manifest)
    keys = [key for key, _ in planned]
    rows = read_jsonl(directory / TRIALS, repair=True)
    done = {row_key(row) for row in rows}
    pending = [(key, call) for key, call in planned if key not in done]
    counts = {}
    for row in rows:
        if row_key(row) in set(keys):
            _count(counts, row)
    bar = tqdm(total=len(keys), initial=len(keys) - len(pending), unit='solve',
               desc=f'{manifest["study"]} solves', disable=not progress, dynamic_ncols=True)
    previous = {name: signal.signal(name, _raise_interrupted)
                for name in (signal.SIGTERM, signal.SIGINT)}
    interrupted = None
    side_files = {}
    try:
        with (directory / TRIALS).open('a') as trials:
            for index, outcome in executor.run([call for _, call in pending]):
                key = pending[index][0]
                row, extras = task.record(manifest, key, outcome)
                for name, item in extras.items():
                    if name not in side_files:
                        side_files[name] = (directory / name).open('a')
                    append_line(side_files[name], item)
                append_line(trials, row)
                rows.append(row)
                _count(counts, row)
                bar.set_description(f'{manifest["study"]} {row["condition"]}')
                bar.set_postfix_str(_rates(counts), refresh=False)
                bar.update()
    except StudyInterruptedError as signal_name:
        interrupted = str(signal_name)
    finally:
        for name, handler in previous.items():
            signal.signal(name, handler)
        # a second signal while shutting down must not leave the outputs unwritten
        ignored = {name: signal.signal(name, signal.SIG_IGN)
                   for name in (signal.SIGTERM, signal.SIGINT)}
        bar.close()
        executor.close()
        for stream in side_files.values():
            stream.close()
        task.write_outputs(directory, manifest, sorted_rows(rows, keys))
        for name, handler in ignored.items():
            signal.signal(name, handler)
    finished = len({row_key(row) for row in rows} & set(keys))
    if interrupted:
        return 130, (f'{manifest["study"]}: interrupted ({interrupted}) after {finished} '
                     f'of {len(keys)} solves; summary and figures of those in {directory}; '
                     f'finish with: sa-experiment {manifest["study"]} --resume {directory}')
    return 0, (f'{manifest["study"]}: {finished} of {len(keys)} solves; rows in '
               f'{directory / TRIALS}, summary and figures in {directory}')


def _count(counts, row):
    good, total = counts.get(row['condition'], (0, 0))
    counts[row['condition']] = (good + bool(row['success']), total + 1)


def _rates(counts):
    return ' '.join(f'{name} {good}/{total}' for name, (good, total) in counts.items())


def summarize(task, directory: Path) -> str:
    """Rebuild summary and figures of ``directory`` from its rows; say where they are."""
    directory = Path(directory)
    manifest = read_manifest(directory)
    keys = [key for key, _ in task.calls(manifest)]
    rows = read_jsonl(directory / TRIALS)
    task.write_outputs(directory, manifest, sorted_rows(rows, keys))
    return f'{manifest["study"]}: summary and figures of {len(rows)} rows in {directory}'
