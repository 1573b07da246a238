"""Rerun views of a run: replayed from its log (`rerun_replay`) or streamed while it flies (`rerun_live`),
both drawn by `scene` in the layout of `blueprint`."""
