"""Score networks ("gradient fields") for DualGF: SDE, DSM loss, network, training, files.

Public API::

    from dualgf.fields import train_field, export_field, load_field

    result = train_field(states, agent_dim=2, task="navigation", kind="target",
                         layout="*agent:2,goal:2,obstacle0:5,...", seed=0, steps=20_000)
    result.export("target.safetensors")             # or export_field(result.model, ...)
    field = load_field("target.safetensors", task="navigation", kind="target")
    scores = field(states_batch)                    # float32 (B, d) -> (B, d_a)
"""

from .constants import FIELD_T, SIGMA, T_EPS
from .export import export_field, load_field, read_field_metadata
from .field import ScoreField
from .layers import GaussianFourierProjection
from .loss import dsm_loss, dsm_loss_with_noise, sample_noise
from .registry import NETWORKS, build_network, register_network
from .sde import diffusion, marginal_std
from .training import TrainResult, train_field, train_field_from_examples

__all__ = [
    "FIELD_T",
    "NETWORKS",
    "SIGMA",
    "T_EPS",
    "GaussianFourierProjection",
    "ScoreField",
    "TrainResult",
    "build_network",
    "diffusion",
    "dsm_loss",
    "dsm_loss_with_noise",
    "export_field",
    "load_field",
    "marginal_std",
    "read_field_metadata",
    "register_network",
    "sample_noise",
    "train_field",
    "train_field_from_examples",
]
