"""Rerun drawing primitives: recordings and timelines, robots from their URDFs, skeletons and series.

Each stage keeps its own recording beside it (``demonstration.recording``, ``retarget.recording``,
``embodiment.recording``, ``sim.recording``) and draws it with these.
"""
