"""Batches and campaigns on Dask: many inputs, one task each, outputs written as they arrive.

- :mod:`tfs.app.batch.inputs` — folders and globs into inputs, outputs named after them;
- :mod:`tfs.app.batch.engine` — tasks, stamps (up-to-date outputs skipped, interrupted batches resumed), the
  summary tables;
- :mod:`tfs.app.batch.cluster` — where the tasks run: a ``dask.distributed`` cluster (embedded ``LocalCluster``
  by default) or a plain loop;
- :mod:`tfs.app.batch.jobs` — the fit, verify and compare jobs; :mod:`tfs.app.batch.campaign` — the push
  campaign's job and report; :mod:`tfs.app.batch.commands` — the batch forms of the commands.
"""
