"""Triangulation speed: a 4-camera, 60 Hz OpenPose 2D capture (body and right hand, a spectator in
two cameras) read, synchronised, associated, tracked and triangulated, against real time.

The capture is the tests' synthetic rig (distorted cameras, 1 px noise, dropped and wrong
detections), written to a temporary folder as OpenPose JSON; the time includes reading the files.
Run:

    .venv/bin/python benchmarks/triangulation_speed.py [--seconds S] [--cameras N] [--repeats N]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from retarget_speed import cpu_model  # noqa: E402
from rig_fixtures import build_scene, write_toml  # noqa: E402

from lerobot_xekbc.skeleton.multiview import TriangulationOptions, triangulate_views  # noqa: E402

FPS = 60.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="capture length (default 10 s)")
    parser.add_argument("--cameras", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--temporal-window", type=int, default=2, help="frames either side of the second pass (0: one pass)"
    )
    args = parser.parse_args()
    frames = int(args.seconds * FPS)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        scene = build_scene(root, frames=frames, cameras=args.cameras, hand=True, fps=FPS)
        write_toml(root / "calibration.toml", scene.cams)
        options = TriangulationOptions(fps=FPS, offsets=scene.offsets, temporal_window=args.temporal_window)
        best = np.inf
        for _ in range(args.repeats):
            start = time.perf_counter()
            capture = triangulate_views(scene.folders, root / "calibration.toml", options)
            best = min(best, time.perf_counter() - start)
    err = np.linalg.norm(capture.sequence.keypoints[..., :3] - scene.truth, axis=-1)
    rate = frames / best
    print(
        f"{args.cameras} cameras x {frames} frames at {FPS:g} Hz (body + right hand, 2 people); "
        f"temporal window {args.temporal_window}; best of {args.repeats}; CPU: {cpu_model()}"
    )
    print("| cameras | frames | seconds | frames/s | x real time | median 3D error (mm) |")
    print("|---:|---:|---:|---:|---:|---:|")
    print(
        f"| {args.cameras} | {frames} | {best:.2f} | {rate:,.0f} | {rate / FPS:.1f} | "
        f"{1000 * np.nanmedian(err):.1f} |"
    )
    print(f"\ngoal: faster than real time ({FPS:g} frames/s): {'yes' if rate > FPS else 'no'}")


if __name__ == "__main__":
    main()
