"""Runs: what a run writes and reads back — the records, the journal and results.json, the other sinks
(plots, progress), provenance, resume, and stopping cleanly."""
