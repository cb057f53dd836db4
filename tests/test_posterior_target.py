"""The posterior DSM target (dualgf.fields.loss.posterior_noise) and training with it."""

from __future__ import annotations

import numpy as np
import torch

from dualgf.examples import sample_support_examples
from dualgf.fields import train_field
from dualgf.fields.loss import posterior_noise


def test_one_reference_gives_back_the_drawn_noise() -> None:
    g = torch.Generator().manual_seed(0)
    clean, z = torch.randn(50, 2, generator=g), torch.randn(50, 2, generator=g)
    std = torch.rand(50, 1, generator=g) + 0.05
    noisy = clean + std * z
    expected = posterior_noise(noisy, std, clean[:, None, :])
    assert torch.allclose(expected, z, atol=1e-5)


def test_it_is_the_mean_of_the_drawn_noise_given_the_noisy_state() -> None:
    # Three clean points on a line, noise 0.4: E[z | x̃] by Monte Carlo in a narrow bin
    # around each probe point, against the closed form.
    rng = np.random.default_rng(0)
    points, std, draws = np.array([-1.0, 0.2, 0.5]), 0.4, 4_000_000
    clean = rng.choice(points, draws)
    z = rng.standard_normal(draws)
    noisy = clean + std * z
    references = torch.tensor(points, dtype=torch.float32)[None, :, None].repeat(3, 1, 1)
    probes = np.array([-0.6, 0.1, 0.9])
    closed = posterior_noise(
        torch.tensor(probes, dtype=torch.float32)[:, None],
        torch.full((3, 1), std),
        references,
    )[:, 0].numpy()
    for probe, value in zip(probes, closed, strict=True):
        near = np.abs(noisy - probe) < 0.01
        assert near.sum() > 10_000
        assert abs(z[near].mean() - value) < 0.03, (probe, z[near].mean(), value)


def test_padding_is_ignored() -> None:
    agent, std = torch.tensor([[0.3, -0.2]]), torch.tensor([[0.2]])
    references = torch.tensor([[[0.0, 0.0], [0.5, 0.1], [9.0, 9.0]]])
    masked = posterior_noise(agent, std, references, torch.tensor([[True, True, False]]))
    assert torch.allclose(masked, posterior_noise(agent, std, references[:, :2]))


def test_training_with_it_groups_by_layout_and_records_the_choice() -> None:
    ex = sample_support_examples("navigation-static", 20, per_layout=100, seed=0)
    runs = {
        target: train_field(
            ex.states,
            agent_dim=ex.agent_dim,
            task="navigation",
            kind="support",
            layout=ex.layout,
            seed=0,
            steps=30,
            batch_size=256,
            hidden_dim=16,
            t_max=0.02,
            progress=False,
            score_target=target,
        )
        for target in ("sample", "posterior")
    }
    assert "score_target" not in runs["sample"].config, "older checkpoints still resume"
    assert runs["posterior"].config["score_target"] == "posterior"
    # The posterior target has far less variance: its training loss is far lower (the
    # held-out loss, Eq. 16's with drawn noise, is not).
    sample_loss = np.mean(runs["sample"].train_losses[-10:])
    posterior_loss = np.mean(runs["posterior"].train_losses[-10:])
    assert posterior_loss < 0.5 * sample_loss, (posterior_loss, sample_loss)
    assert all(np.isfinite(runs["posterior"].train_losses))
