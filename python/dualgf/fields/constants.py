"""Constants of the score-field code, each with its source.

"Paper" is Wu et al., *Example-based planning via Dual Gradient Fields*
(``shared/paper/dualgf-paper.txt``); "reference" is the authors' earlier public
code (TarGF), as summarised in ``shared/notes/reference-environments.md`` §2.
Values marked "ours" are choices of this implementation.
"""

from __future__ import annotations

from dualgf.errors import InvalidInputError

# --- SDE ------------------------------------------------------------------
#: σ of the VE-SDE, p_0t = N(s(0), (σ^{2t} − 1) / (2 ln σ) I).  Paper App. C.1, Eq. 16.
SIGMA: float = 25.0
#: Lower end of the training-time distribution t ~ U(T_EPS, 1).  Reference code
#: (the paper's Eq. 16 writes U(0, 1); σ(0) = 0 would divide by zero).
T_EPS: float = 1e-5
#: Noise level at which the fields are read for planning.  Paper App. C.1 ("For all
#: tasks, our method chooses t = 0.01"), also App. D.3.
FIELD_T: float = 0.01
#: Added to σ(t) before dividing the network output by it.  Reference code
#: (``h / (σ(t) + 1e-7)``).
STD_EPS: float = 1e-7
#: Added under the square root of a box distance feature (``navigation-box-mlp``), so that
#: it stays differentiable inside a box, where the nearest-point offset is zero. Ours.
BOX_DISTANCE_EPS: float = 1e-12

# --- Network ----------------------------------------------------------------
#: Gaussian Fourier features of t: output width (sin and cos halves).  Reference code
#: (``GaussianFourierProjection(embed_dim=32)``).
FOURIER_DIM: int = 32
#: Standard deviation of the fixed random frequencies W ~ N(0, 30²).  Reference code.
FOURIER_SCALE: float = 30.0
#: Hidden width of the encoders and the fusion MLP.  Ours (the paper gives no size for
#: Navigation; the reference ball net uses 64).  Modest because training runs on CPU.
HIDDEN_DIM: int = 128

# --- Optimisation (reference code; the paper gives none) ---------------------
#: Adam learning rate.  Reference code.
LEARNING_RATE: float = 2e-4
#: Adam betas.  Reference code.
ADAM_BETAS: tuple[float, float] = (0.5, 0.999)
#: Batch size.  Reference code.
BATCH_SIZE: int = 2048
#: Fraction of the examples held out to monitor the DSM loss.  Ours.
HELD_OUT_FRACTION: float = 0.02
#: Steps between held-out evaluations (and, by default, checkpoints).  Ours.
EVAL_EVERY: int = 500
#: Chunk size for evaluating the held-out loss without building a huge batch.  Ours.
EVAL_CHUNK: int = 8192

# --- Field file format ------------------------------------------------------
#: Key of the JSON metadata in a field file's safetensors ``__metadata__``.  Ours.
FIELD_METADATA_KEY: str = "dualgf"
#: Name of the JSON metadata entry inside a format-1 (TorchScript) archive.  Ours.
FIELD_EXTRA_FILE: str = "dualgf.json"
#: Value of the ``format`` key in that JSON.  Ours.
FIELD_FORMAT: str = "dualgf-field"
#: Version of the field-file format; bump on incompatible changes.  Ours: 1 was a
#: TorchScript archive, 2 is safetensors weights plus the network's registry name (issue 28).
FIELD_FORMAT_VERSION: int = 2
#: The file suffix of a field file of format 2.
FIELD_SUFFIX: str = ".safetensors"
#: Value of the ``format`` key of a training checkpoint.  Ours.
CHECKPOINT_FORMAT: str = "dualgf-train-checkpoint"
#: Version of the training-checkpoint format.  Ours.
CHECKPOINT_FORMAT_VERSION: int = 1

#: Field kinds (paper §4.4: the target and the support score network).
KINDS: tuple[str, str] = ("target", "support")


def check_kind(kind: object) -> str:
    """``'target'`` or ``'support'`` (:data:`KINDS`)."""
    if kind not in KINDS:
        raise InvalidInputError(f"kind must be one of {KINDS}, got {kind!r}")
    return str(kind)
