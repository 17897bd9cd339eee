"""``mocapctl batch``: one file-to-file command over many takes, on one machine or a Dask cluster.

Each take is a job (:class:`.takes.Job`: an input, the output the template names for it).

- :mod:`.command`: the command as the runner needs it (its name, where it imports
  from, the argv of one job); ``mocapctl/commands/batch.py`` reads which commands
  qualify (any click command with an input argument and an output: a second
  argument or ``-o``) off their click parameters, since no module here knows click;
- :mod:`.takes`: inputs (files, globs, a list), the output template, the plan of jobs;
- :mod:`.manifest`: the JSON-lines record of every job, which makes a run
  resumable;
- :mod:`.runner`: the work of one job in a worker (:func:`.runner.run_job`,
  the command's own click object run in-process by the CLI edge's
  ``mocapctl.messages.run``) and the loop that hands jobs to the engine, each
  within its time limit;
- :mod:`.engine`: Dask distributed, a ``concurrent.futures.Future`` per job,
  on a ``LocalCluster`` of ours (TLS with a certificate made for the run) or
  an existing scheduler (the ``batch`` extra).
"""
