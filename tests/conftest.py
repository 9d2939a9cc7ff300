"""Shared test setup: offline Hugging Face access, the test helpers folder on the path, and the
float settings each test leaves as it found them."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
import torch

os.environ.setdefault("HF_HUB_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(autouse=True)
def _float_settings_restored():  # noqa: ANN202
    """A policy's training ``forward`` flushes subnormals for the process (as in lerobot-train, where
    backward runs outside it); undo it after each test, so that no other test runs flushed."""
    from lerobot_xekbc.ebm.denormals import denormals_flushed

    before = denormals_flushed()
    yield
    torch.set_flush_denormal(before)
