"""Composing and validating configs: the Hydra composition, the config groups' schemas, Hydra's internals behind one adapter, the composed physics of a run, designs from a CSV file."""
