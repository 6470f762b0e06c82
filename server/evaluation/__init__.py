"""The paper's evaluation (Section "Experimental Results"): every (problem, configuration,
seed) of a test split solved under one time limit, the results table and the report.

``runs`` holds one run's task and result row, the code a worker process runs for it and the
results table on disk (the ledger a rerun resumes from); ``executor`` the ``Executor``
protocol with the registered executors (``local``: worker processes on this machine);
``report`` the percent solved per family and configuration, beside the paper's, with times and
plots.  The command is ``lazytamp evaluate`` (``lazytamp.server.commands.evaluate``).
"""
