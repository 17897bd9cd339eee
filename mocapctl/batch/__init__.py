"""``mocapctl batch``: one file-to-file command over many takes, on one machine or a Dask cluster.

- :mod:`.command`: which commands can run in a batch (any click command with
  an input argument and an output: a second argument or ``-o``), and the argv
  of one take;
- :mod:`.takes`: inputs (files, globs, a list) and the output template;
- :mod:`.manifest`: the JSON-lines record of every take, which makes a run
  resumable;
- :mod:`.runner`: the work of one take in a worker (:func:`.runner.run_take`,
  the command's own click object run in-process) and the loop that hands
  takes to the engine, each within its time limit;
- :mod:`.engine`: Dask distributed, a ``concurrent.futures.Future`` per take,
  on a ``LocalCluster`` of ours (TLS with a certificate made for the run) or
  an existing scheduler (the ``batch`` extra).
"""
