"""An example pgrc plugin package for the soccer world (see ``dive`` and docs/writing-plugins.md)."""
