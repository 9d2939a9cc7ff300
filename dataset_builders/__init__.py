"""Converters from human demonstrations to per-robot LeRobotDatasets (v3.0).

``build_datasets`` reads any number of demo files, retargets each to every robot and writes one
dataset per robot, atomically; ``push_datasets`` publishes them through LeRobot's ``push_to_hub``.
Import-light: LeRobot, Pinocchio and torch load only when a build runs.
"""

from dataset_builders.build import BuildOptions, BuildReport, build_datasets
from dataset_builders.inputs import expand_inputs

__all__ = ["BuildOptions", "BuildReport", "build_datasets", "expand_inputs"]
