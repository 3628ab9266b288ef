"""Every solver on every problem, on the same footing (``python -m uavrl.compare``).

:mod:`uavrl.compare.settings` (``compare.*``, ``solver.*``), :mod:`uavrl.compare.job` (one job: a
solver on a case, or a case's ground truth), :mod:`uavrl.compare.__main__` (the whole comparison),
:mod:`uavrl.compare.truth` (each case's ground truth), :mod:`uavrl.compare.folder` (the folder's
record), :mod:`uavrl.compare.assemble`, :mod:`uavrl.compare.statistics` and :mod:`uavrl.compare.report`
(compare.json, COMPARE.md and the figures)."""
