"""Layer 5, everything that writes: files (atomic writes, output folders, strict JSON),
figures (one helper, `figures.new_figure` / `save_figure`), Rerun recordings, and the files of
each study and subcommand (trajectory, compare, reproduce, optimize, validation, paths).

Belongs here: any function that creates a file or folder (the only layer allowed to:
tests/test_layout.py checks it). May import: studies (to render their results), sim, planning,
paths, model, foundation modules; never cli. matplotlib and rerun are imported inside the
functions that draw.
"""
