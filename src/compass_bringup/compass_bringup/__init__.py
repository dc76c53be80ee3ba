"""Compass bring-up: the whole stack on one frame (pipeline), compass-stack, the demo, launch and config."""
