"""Robots are drawn from their URDF's own mesh files where it has them (the SO-101's STL meshes)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
from rrd_tools import column_values, entity_frames

from lerobot_xekbc.kinematics import load_card
from lerobot_xekbc.kinematics.meshes import resolve_mesh
from lerobot_xekbc.viz.robot import RobotDrawing


def test_package_meshes_resolve_through_example_robot_data() -> None:
    model = load_card("so101").model
    meshes = [v for v in model.visuals if v.shape == "mesh"]
    assert meshes and all(v.mesh.startswith("package://") for v in meshes)
    for visual in meshes:
        path = resolve_mesh(visual.mesh, model.source)
        assert path is not None and path.suffix.lower() == ".stl" and path.stat().st_size > 1000, visual.mesh
    assert resolve_mesh("package://nowhere/missing.stl", model.source) is None


def test_the_so101_recording_carries_its_meshes_on_its_links(tmp_path: Path) -> None:
    model = load_card("so101").model
    rec = rr.RecordingStream("xekbc_test_meshes")
    path = tmp_path / "so101.rrd"
    rec.save(path)
    drawing = RobotDrawing(model, "robot")
    drawing.log_geometry(rec)
    for t, q in enumerate(np.linspace(model.lower * 0.5, model.upper * 0.5, 5)):
        rec.set_time("frame", sequence=t)
        drawing.log_pose(rec, q)
    rec.flush()
    rec.disconnect()
    entities = entity_frames(path)
    mesh_entities = [e for e in entities if "/visual_" in e and column_values(path, e, "Asset3D:blob")]
    drawn_links = {e.split("/")[2] for e in mesh_entities}
    chain_links = set(drawing.links)
    assert len(drawn_links & chain_links) >= 5  # every moving link of the arm has its mesh
    blob = np.asarray(column_values(path, mesh_entities[0], "Asset3D:blob")[0]).ravel()
    assert blob.size > 1000  # the STL's bytes, not a path
    media = column_values(path, mesh_entities[0], "Asset3D:media_type")
    assert media and "stl" in str(media[0]).lower()
