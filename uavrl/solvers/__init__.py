"""The solvers, each a ``prepare(cfg) -> job`` and a ``run(job, folder, resumed) -> status``.

* :mod:`uavrl.solvers.agent`: an agent (TD3, DDPG, ...) trained on the design MDP (``uavrl.train``);
* :mod:`uavrl.solvers.optimizer`: a baseline optimiser on the same objective (``uavrl.optimize``);
* :mod:`uavrl.solvers.scan`: the validated ground truth (``uavrl.scan``).

The entry points are thin wrappers around them; ``uavrl.compare`` runs all of them, so no entry point
imports another.
"""
