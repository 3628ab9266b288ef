"""The solvers, each a ``prepare(cfg) -> job`` and a ``run(job, folder, resumed) -> status``.

* :mod:`uavrl.solvers.training`: an agent (TD3, DDPG, ...) trained on the design MDP (``uavrl.train``);
* :mod:`uavrl.solvers.baseline`: a baseline optimiser on the same objective (``uavrl.optimize``);
* :mod:`uavrl.solvers.ground_truth`: the validated ground truth (``uavrl.scan``).

The entry points are thin wrappers around them; ``uavrl.compare`` runs all of them, so no entry point
imports another.
"""
