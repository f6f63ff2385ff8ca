"""Viewers of a run: :mod:`dslam.viz.rerun_log` (rerun recordings) and :mod:`dslam.viz.live` (recording
while a run goes)."""
