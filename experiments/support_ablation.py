"""Which of the two changes makes the ball support field push touching balls apart?

Trains the support network briefly on each pair of (network, examples): the reference
graph network ``ball-gnn`` or the pairwise ``ball-pair``, on support examples drawn by the
paper's A.2 procedure (``paper``: physics overlap removal) or uniformly over the free space
(``uniform``: then hard-disc Monte Carlo). All runs share the seed, the budget (``--steps``
at batch 128, t ~ U(ε, 0.05), Adam lr 1e-3, one torch thread) and the probe of
``experiments/probe_ball_support.py``: the median repulsion ``score(1).x − score(0).x`` of two
balls at the table's centre at the given gaps, at t = 0.01, beside the exact value for an
isolated pair of hard discs.

Run: ``python experiments/support_ablation.py [--steps 800] [--examples 20000]``
(about 3 minutes per run for ball-gnn and 1.5 for ball-pair on one core).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

import dualgf
from dualgf.families.balls.exact import monte_carlo_pair_repulsion
from dualgf.families.balls.networks import ball_layout
from dualgf.fields import FIELD_T, build_network
from dualgf.fields.loss import dsm_loss

sys.path.insert(0, str(Path(__file__).parent))
from probe_ball_support import GAPS_M, probe_states


def train_and_probe(network: str, procedure: str, steps: int, count: int) -> list[float]:
    examples = dualgf.sample_support_examples("clustering", count, seed=0, procedure=procedure)
    states = torch.tensor(examples.states)
    columns = torch.tensor(examples.state_layout.agent_columns)
    torch.manual_seed(0)
    net = build_network(network, ball_layout(30), "support", hidden_dim=64)
    optimiser = torch.optim.Adam(net.parameters(), lr=1e-3, betas=(0.5, 0.999))
    gen = torch.Generator().manual_seed(1)
    for _ in range(steps):
        batch = states[torch.randint(0, len(states), (128,), generator=gen)]
        loss = dsm_loss(net, batch, len(columns), gen, t_max=0.05, agent_columns=columns)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    out = []
    with torch.no_grad():
        for gap in GAPS_M:
            s = torch.tensor(probe_states(gap))
            g = net(s, torch.full((len(s),), FIELD_T)).numpy()
            out.append(float(np.median(g[:, 2] - g[:, 0])))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=800)
    parser.add_argument("--examples", type=int, default=20_000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    exact = [monte_carlo_pair_repulsion(g) for g in GAPS_M]
    gaps = " | ".join(f"{100 * g:g} cm" for g in GAPS_M)
    print(f"repulsion at gaps {', '.join(f'{100 * g:g}' for g in GAPS_M)} cm, {args.steps} steps")
    print(f"| network | examples | {gaps} | time |")
    print("|---|---|" + "---|" * (len(GAPS_M) + 1))
    for network in ("ball-gnn", "ball-pair"):
        for procedure in ("paper", "uniform"):
            start = time.perf_counter()
            values = train_and_probe(network, procedure, args.steps, args.examples)
            cells = " | ".join(f"{v:.2f}" for v in values)
            print(f"| {network} | {procedure} | {cells} | {time.perf_counter() - start:.0f} s |")
    print(f"| exact, isolated pair | | {' | '.join(f'{v:.2f}' for v in exact)} | |")


if __name__ == "__main__":
    main()
