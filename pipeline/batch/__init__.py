"""Many logs at once (issue 13): ``swaylab batch`` on Dask, resumable, one row and page per log.

In: log paths or globs, an output directory, the springs and payload every log is estimated
with, and a Dask client (a local cluster of processes, or ``--scheduler`` for an existing one).
Out: ``DIR/results.parquet`` + ``DIR/results.csv`` (one row per log, :mod:`.rows`),
``DIR/index.html`` linking ``DIR/logs/NAME/index.html`` (each log's page, estimate files and
row). A rerun skips logs whose content and settings are unchanged.

Modules: ``logs`` (globs -> logs), ``hashing`` (content and settings hashes), ``settings``,
``rows`` (the results columns), ``task`` (one log on a worker), ``folder`` (a log's folder,
atomic, reusable), ``figure`` + ``pages`` + ``templates/`` (HTML, autoescaped), ``results``
(tables), ``cluster`` (Dask client), ``run`` (orchestration), ``errors``.
Orchestration sits above the stages: it imports ingest and estimate; no stage imports it.
"""

from pipeline.batch.cluster import dask_client
from pipeline.batch.logs import BatchLog, expand_logs
from pipeline.batch.run import BatchResult, run_batch
from pipeline.batch.settings import BatchSettings

__all__ = ["BatchLog", "BatchResult", "BatchSettings", "dask_client", "expand_logs",
           "run_batch"]
