"""Reproduce the paper with one command: ``python -m uavrl.reproduce [reproduce=quick]`` (``make reproduce``).

:mod:`uavrl.reproduce.plan` runs the work as Hydra multiruns of the project's own entry points
(each job in its own folder under ``reproduce.dir/jobs``, ``resume=auto``, so an interrupted
reproduction re-run with the same command recomputes only the missing jobs, and jobs run elsewhere
can be copied in and assembled); :mod:`uavrl.reproduce.report` assembles ``REPORT.md``,
``report.html`` and ``report.json`` from the job folders.
"""
