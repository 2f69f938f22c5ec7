"""An example pgrc plugin package (see ``careful`` and docs/writing-plugins.md)."""
