"""The learners of mjx_harvest, imported as ``mjx_harvest.agents``."""
