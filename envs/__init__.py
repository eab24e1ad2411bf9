"""The tasks of mjx_harvest, imported as ``mjx_harvest.envs``."""
