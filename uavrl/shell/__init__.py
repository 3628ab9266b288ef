"""The run-time shell of every command: the entry-point runner and its exit statuses, the orchestrator of a study's phases, run folders, resource limits and time estimates, launchers, loggers."""
