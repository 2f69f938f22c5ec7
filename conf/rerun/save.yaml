# Rerun: save (the rerun sink's keys and their defaults: plugins/rerun/plugin.py, RerunOptions)
defaults:
  - /rerun_schema@_here_
  - _self_
mode: "save"
