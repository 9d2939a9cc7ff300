"""A real multi-camera OpenPose capture triangulated here and by an established tool: the right arm compared.

Give the camera folders of OpenPose 2D JSON, their calibration and the other tool's 3D result of the
same files (a TRC, or anything ``xekbc demo-info`` reads). Both go through the same demonstration
pipeline (gap filling, smoothing, the human-arm fit), and the script prints the segment lengths, the
elbow-flexion range and the per-frame differences, then checks that ``demo-info`` on the written
OpenPose 3D folder agrees with ``demo-info`` on the camera folders. Run:

    .venv/bin/python benchmarks/real_capture_triangulation.py --cameras CAM1 CAM2 ... \\
        --calibration FILE --reference TRC [--fps 60]

Without arguments it runs nothing (``make bench`` runs every script): the capture is the user's.

docs/demonstrations.md ("A real capture beside Pose2Sim") runs it on Pose2Sim's demo capture.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from retarget_speed import cpu_model  # noqa: E402

from lerobot_xekbc.demonstration.load import load_demonstration  # noqa: E402
from lerobot_xekbc.skeleton.body25 import BODY25_NAMES  # noqa: E402

ARM = ("RShoulder", "RElbow", "RWrist")
BODY = ("RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist", "RHip", "LHip", "RKnee", "LKnee")


def rigid_alignment(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and shift taking points ``a`` (N, 3) onto ``b`` in the least-squares sense (Kabsch)."""
    ok = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1)
    ca, cb = a[ok].mean(axis=0), b[ok].mean(axis=0)
    u, _, vt = np.linalg.svd((b[ok] - cb).T @ (a[ok] - ca))
    rot = u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt
    return rot, cb - rot @ ca


def jitter_mm(points: np.ndarray) -> float:
    """Median norm of the second difference over frames, mm per frame squared: detection noise."""
    accel = np.linalg.norm(points[2:] - 2 * points[1:-1] + points[:-2], axis=-1)
    return float(np.nanmedian(accel) * 1000)


def _xekbc(*args: str) -> str:
    exe = Path(sys.executable).with_name("xekbc")
    done = subprocess.run([str(exe), *args], capture_output=True, text=True, check=False)
    if done.returncode:
        raise SystemExit(f"xekbc {' '.join(args)} failed:\n{done.stderr}")
    return done.stdout


def main() -> None:
    if len(sys.argv) == 1:
        print(
            "real_capture_triangulation: give --cameras, --calibration and --reference (see the docstring); skipped"
        )
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cameras", nargs="+", required=True, help="OpenPose 2D folders, one per camera")
    parser.add_argument("--calibration", required=True)
    parser.add_argument("--reference", required=True, help="the other tool's 3D result (e.g. a TRC)")
    parser.add_argument("--fps", type=float, default=30.0)
    args = parser.parse_args()
    fps = f"{args.fps:g}"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "capture3d"
        start = time.perf_counter()
        printed = _xekbc(
            "triangulate", *args.cameras, "--calibration", args.calibration, "--fps", fps, "--out", str(out)
        )
        seconds = time.perf_counter() - start
        written = json.loads(_xekbc("demo-info", str(out), "--json"))
        direct = json.loads(
            _xekbc("demo-info", *args.cameras, "--calibration", args.calibration, "--fps", fps, "--json")
        )
        reference = json.loads(_xekbc("demo-info", args.reference, "--json"))
        ours_demo, ref_demo = load_demonstration(out), load_demonstration(args.reference)

    frames = min(ours_demo.raw.num_frames, ref_demo.raw.num_frames)
    idx = [BODY25_NAMES.index(n) for n in BODY]
    pa = ours_demo.raw.keypoints[:frames, idx, :3]
    pb = ref_demo.raw.keypoints[:frames, idx, :3]
    rot, shift = rigid_alignment(pa.reshape(-1, 3), pb.reshape(-1, 3))
    aligned = pa @ rot.T + shift
    flex_a = np.degrees(ours_demo.motion.elbow_flexion[:frames])
    flex_b = np.degrees(ref_demo.motion.elbow_flexion[:frames])
    a, b = written, reference

    print(f"{len(args.cameras)} cameras, {a['frames']} frames at {a['fps']:g} fps; CPU: {cpu_model()}")
    print(f"xekbc triangulate took {seconds:.1f} s (command start included)")
    print("\n".join(line for line in printed.splitlines() if "points used" in line))
    print("\n| right arm | xekbc triangulate | reference | difference |")
    print("|---|---:|---:|---:|")
    for key, label in (("upper_arm_m", "upper arm (m)"), ("forearm_m", "forearm (m)")):
        print(f"| {label} | {a[key]:.3f} | {b[key]:.3f} | {(a[key] - b[key]) * 1000:+.0f} mm |")
    (a0, a1), (b0, b1) = a["elbow_flexion_deg"], b["elbow_flexion_deg"]
    print(
        f"| elbow flexion, min .. max (deg) | {a0:.1f} .. {a1:.1f} | {b0:.1f} .. {b1:.1f} | {a0 - b0:+.1f} / {a1 - b1:+.1f} |"
    )
    qa, qb = np.percentile(flex_a, [5, 95]), np.percentile(flex_b, [5, 95])
    print(
        f"| elbow flexion, 5th .. 95th percentile (deg) | {qa[0]:.1f} .. {qa[1]:.1f} | {qb[0]:.1f} .. {qb[1]:.1f} | "
        f"{qa[0] - qb[0]:+.1f} / {qa[1] - qb[1]:+.1f} |"
    )
    print(
        f"| elbow flexion per frame, median abs. difference (deg) | | | {np.median(np.abs(flex_a - flex_b)):.1f} |"
    )
    for name in ARM:
        k = BODY.index(name)
        d = np.linalg.norm(aligned[:, k] - pb[:, k], axis=-1) * 1000
        print(f"| {name} per frame, median distance (mm, rigidly aligned) | | | {np.nanmedian(d):.0f} |")
    print(f"| jitter: median second difference (mm/frame^2) | {jitter_mm(pa):.1f} | {jitter_mm(pb):.1f} | |")
    keys = ("frames", "fps", "upper_arm_m", "forearm_m", "elbow_flexion_deg", "joint_range_deg")
    same = all(written[k] == direct[k] for k in keys)
    print(
        f"\ndemo-info on the OpenPose 3D output agrees with demo-info on the camera folders: {'yes' if same else 'NO'}"
    )


if __name__ == "__main__":
    main()
