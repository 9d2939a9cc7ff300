"""The energy-based model core shared by the IBC policy and the human embodiment model (§3.4.1).

An MLP energy E(s, a), trained with InfoNCE against uniform counter-examples (eqs. 25-28), and the
two derivative-free minimisers of E over a: the paper's iterative importance sampling (Algorithm 2)
and IBC's softmax-resampling optimiser.
"""

from lerobot_xekbc.ebm.energy import EnergyMLP
from lerobot_xekbc.ebm.inference import SamplerConfig, importance_sampling, softmax_resampling
from lerobot_xekbc.ebm.loss import info_nce_loss, uniform_counter_examples

__all__ = [
    "EnergyMLP",
    "SamplerConfig",
    "importance_sampling",
    "info_nce_loss",
    "softmax_resampling",
    "uniform_counter_examples",
]
