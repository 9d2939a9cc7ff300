"""Rerun recordings of demonstrations, robots and energies (entity paths mirror the scene)."""
