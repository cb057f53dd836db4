"""Sweeps on Ray: grids of trainings and evaluations (the paper's ablations, App. D.1-D.3,
and planner tuning), run locally or on a cluster, resumable (``dualgf sweep SPEC``).

    from dualgf.sweeps import run_sweep
    report = run_sweep("d3-support-noise", "out/sweeps/d3-support-noise", workers=2)

Ray is an optional dependency (``pip install 'dualgf[distributed]'``); ``serial=True`` runs
the same trials in this process without it.
"""

from __future__ import annotations

from .spec import load_spec, shipped_spec_path, shipped_specs

__all__ = ["load_spec", "run_sweep", "shipped_spec_path", "shipped_specs"]


def __getattr__(name: str) -> object:
    # The runner imports the planners and the trainer; load them on first use.
    if name == "run_sweep":
        from .runner import run_sweep

        return run_sweep
    raise AttributeError(name)
