"""The energy-based model core shared by the IBC policy and the human embodiment model (§3.4.1).

An energy E(s, a) (the paper's MLP, a quadratic well around an MLP of the state, or several such
wells), trained with
InfoNCE against counter-examples (eqs. 25-28) drawn by proposals that state their own log-density,
and the two derivative-free minimisers of E over a: the paper's iterative importance sampling
(Algorithm 2) and IBC's softmax-resampling optimiser.
"""

from lerobot_xekbc.ebm.energy import EnergyMLP, QuadraticEnergy
from lerobot_xekbc.ebm.inference import SamplerConfig, importance_sampling, softmax_resampling
from lerobot_xekbc.ebm.loss import (
    batch_counter_examples,
    centred_counter_examples,
    centred_proposal_log_density,
    info_nce_loss,
    proposal_log_density,
    uniform_counter_examples,
)
from lerobot_xekbc.ebm.proposals import (
    AroundCentresProposal,
    AroundSourcesProposal,
    Proposal,
    UniformProposal,
)
from lerobot_xekbc.ebm.wells import WellsEnergy

__all__ = [
    "AroundCentresProposal",
    "AroundSourcesProposal",
    "EnergyMLP",
    "Proposal",
    "QuadraticEnergy",
    "SamplerConfig",
    "batch_counter_examples",
    "centred_counter_examples",
    "centred_proposal_log_density",
    "importance_sampling",
    "info_nce_loss",
    "proposal_log_density",
    "softmax_resampling",
    "UniformProposal",
    "WellsEnergy",
    "uniform_counter_examples",
]
