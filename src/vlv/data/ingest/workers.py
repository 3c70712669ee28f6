"""Running units of ingestion work (`ingest_file`) in worker processes, so that a file that crashes or
hangs the decoder costs only its own manifest line."""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from typing import Any

from vlv.data.ingest.segments import IngestParams, ingest_file
from vlv.data.store import VideoInfo


def run_units(
    tasks: list[tuple[int, bytes, str]], params: IngestParams, workers: int, file_timeout_s: float = 0.0
) -> Iterator[tuple[int, dict[str, Any], list[VideoInfo]]]:
    """Run `ingest_file` over tasks, yielding (task index, record, video) as units finish.

    workers = 0 runs inline. Otherwise units run in loky worker processes with at most `workers` in
    flight; when a worker dies (a segfault in the decoder), the units that were in flight are run
    again one at a time, and the one that kills its worker alone is reported as a crash. A unit
    running longer than `file_timeout_s` (> 0) has its worker killed and is reported as timed out."""
    if workers <= 0:
        for i, path, rel in tasks:
            yield (i, *ingest_file(path, rel, params))
        return
    from concurrent.futures import FIRST_COMPLETED, wait

    # A private loky pool, not loky's process-wide reusable one: joblib (a hydra/launcher=joblib sweep,
    # or any joblib.Parallel in the same process) keeps its own executor in that same global slot and
    # breaks on finding ours there.
    from joblib.externals.loky import ProcessPoolExecutor
    from joblib.externals.loky.process_executor import BrokenProcessPool

    pending = list(reversed(tasks))
    suspects: list[tuple[int, bytes, str]] = []
    while pending or suspects:
        solo = bool(suspects)
        queue = [suspects.pop()] if solo else pending
        ex = ProcessPoolExecutor(max_workers=1 if solo else workers)
        running: dict[Any, tuple[int, bytes, str]] = {}
        started: dict[Any, float] = {}
        crashed = False
        while (queue or running) and not crashed:
            while queue and len(running) < (1 if solo else workers):
                t = queue.pop()
                fut = ex.submit(ingest_file, t[1], t[2], params)
                running[fut], started[fut] = t, time.monotonic()
            limit = None
            if file_timeout_s > 0:
                limit = max(0.0, min(started[f] for f in running) + file_timeout_s - time.monotonic())
            done, _ = wait(list(running), timeout=limit, return_when=FIRST_COMPLETED)
            if not done and limit is not None:  # a unit ran past its time: kill the workers
                late = min(running, key=lambda f: started[f])
                t = running.pop(late)
                ex.shutdown(wait=False, kill_workers=True)
                yield t[0], {"file": t[2], "status": "skipped",
                             "reason": f"decoder timed out after {file_timeout_s:g} s"}, []
                pending.extend(sorted(running.values(), key=lambda t: -t[0]))  # innocent: run again
                running.clear()
                break
            for fut in done:
                t = running.pop(fut)
                try:
                    rec, video = fut.result()
                except BrokenProcessPool as e:
                    crashed = True
                    if solo:
                        codes = re.search(r"exit codes of the workers are (\{[^}]*\})", str(e))
                        how = codes.group(1) if codes else str(e).splitlines()[0]
                        yield t[0], {"file": t[2], "status": "skipped",
                                     "reason": f"decoder crashed (worker process died: {how})"}, []
                    else:
                        suspects.append(t)
                    continue
                yield t[0], rec, video
        ex.shutdown(wait=not crashed, kill_workers=crashed)
        if crashed:
            suspects.extend(running.values())  # in flight when the pool broke: retried one at a time
            suspects.sort(key=lambda t: -t[0])
