"""The paper's Navigation and Tracking results (Table 1: TRS and SR; Table 4: TR and SR;
Table 3: DualGF (Image), TRS and SR, App. D.4),
as ``(mean, std)`` over its 5 seeds, by our planner name. ``dualgf eval --pages`` writes
them beside ours; they are the paper's numbers, not ours.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

_TASKS = ("navigation-static", "navigation-dynamic", "tracking")

#: ``planner -> (the paper's name, {(metric): ((mean, std) per task)})``.
_TABLES: dict[str, tuple[str, dict[str, tuple[tuple[float, float], ...]]]] = {
    "sac": (
        "RL(SAC)",
        {
            "trs": ((9.1, 0.6), (8.3, 0.4), (0.0, 0.0)),
            "sr": ((0.21, 0.04), (0.19, 0.01), (0.21, 0.02)),
            "tr": ((44.4, 5.7), (42.4, 0.8), (0.2, 0.0)),
        },
    ),
    "gail": (
        "GAIL",
        {
            "trs": ((1.5, 0.4), (1.6, 1.0), (0.1, 0.1)),
            "sr": ((0.35, 0.01), (0.20, 0.02), (0.18, 0.04)),
            "tr": ((4.4, 1.1), (7.5, 4.3), (0.6, 0.5)),
        },
    ),
    "rce": (
        "RCE",
        {
            "trs": ((2.2, 1.2), (2.2, 0.4), (0.1, 0.0)),
            "sr": ((0.13, 0.01), (0.22, 0.04), (0.17, 0.03)),
            "tr": ((15.7, 7.9), (9.8, 0.1), (0.4, 0.1)),
        },
    ),
    "targf-sac": (
        "TarGF(SAC)",
        {
            "trs": ((7.0, 0.2), (4.4, 0.3), (0.2, 0.1)),
            "sr": ((0.19, 0.02), (0.19, 0.01), (0.18, 0.04)),
            "tr": ((36.2, 3.9), (0.7, 0.4), (0.1, 0.0)),
        },
    ),
    "dualgf-wo-sup": (
        "DualGF (wo Sup)",
        {
            "trs": ((0.0, 0.0), (0.9, 0.1), (0.0, 0.0)),
            "sr": ((0.07, 0.01), (0.09, 0.03), (0.11, 0.04)),
            "tr": ((0.0, 0.0), (13.1, 4.9), (0.2, 0.06)),
        },
    ),
    "dualgf": (
        "DualGF",
        {
            "trs": ((30.0, 1.5), (26.2, 6.5), (3.4, 0.1)),
            "sr": ((0.37, 0.02), (0.39, 0.05), (0.56, 0.03)),
            "tr": ((81.3, 0.4), (66.9, 7.3), (6.0, 0.5)),
        },
    ),
    # Table 3 (App. D.4); the paper gives no TR for it.
    "dualgf-image": (
        "DualGF (Image)",
        {
            "trs": ((16.4, 1.0), (15.7, 2.7), (0.4, 0.0)),
            "sr": ((0.24, 0.02), (0.26, 0.02), (0.27, 0.01)),
        },
    ),
    "prm": (
        "PRM (reference)",
        {
            "trs": ((37.8, 3.6), (39.5, 3.3), (4.1, 0.9)),
            "sr": ((0.45, 0.04), (0.47, 0.04), (0.16, 0.04)),
            "tr": ((85.0, 0.4), (84.0, 0.1), (25.7, 0.4)),
        },
    ),
    "potential-field": (
        "Potential Field",
        {
            "trs": ((34.8, 0.8), (23.2, 5.6), (2.2, 0.6)),
            "sr": ((0.45, 0.00), (0.28, 0.07), (0.09, 0.02)),
            "tr": ((77.4, 1.8), (84.3, 0.3), (22.4, 2.4)),
        },
    ),
}

#: ``planner -> (the paper's name, {(task, metric): (mean, std)})``.
PAPER_RESULTS: Mapping[str, tuple[str, Mapping[tuple[str, str], tuple[float, float]]]] = (
    MappingProxyType(
        {
            planner: (
                name,
                MappingProxyType(
                    {
                        (task, metric): value
                        for metric, values in metrics.items()
                        for task, value in zip(_TASKS, values, strict=True)
                    }
                ),
            )
            for planner, (name, metrics) in _TABLES.items()
        }
    )
)
