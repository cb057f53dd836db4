"""The posterior DSM target (dualgf.fields.loss.posterior_noise); training with it is in
test_fields.py."""

from __future__ import annotations

import numpy as np
import torch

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
