"""Parameter campaigns: a campaign TOML -> cases -> runs on an executor -> fits and figures.

>>> from pfdem.campaigns import load_campaign, run_campaign       # doctest: +SKIP
>>> result = run_campaign(load_campaign("campaigns/front_speed_vs_tilt.toml"))  # doctest: +SKIP

See docs/campaigns.md for the campaign format, executors and resume semantics.
"""

from __future__ import annotations

import importlib
from typing import Any

# Lazy: a spawned worker imports pfdem.campaigns.executors to run its initializer, which must
# cap the thread pools before anything imports numpy or numba.
_EXPORTS = {
    "CampaignInterrupted": "engine",
    "CampaignResult": "engine",
    "CaseTask": "case_run",
    "run_campaign": "engine",
    "run_pfdem_case": "case_run",
    "ClusterOptions": "cluster_options",
    "JobQueueExecutor": "jobqueue",
    "DaskExecutor": "executors",
    "Executor": "executors",
    "ProcessPoolExecutor": "executors",
    "WorkerLostError": "executors",
    "make_executor": "executors",
    "CampaignError": "spec",
    "CampaignSpec": "spec",
    "Case": "spec",
    "build_cases": "spec",
    "campaign_from_mapping": "spec",
    "load_campaign": "spec",
}

__all__ = [
    "CampaignError",
    "CampaignInterrupted",
    "CampaignResult",
    "CampaignSpec",
    "Case",
    "CaseTask",
    "ClusterOptions",
    "DaskExecutor",
    "Executor",
    "JobQueueExecutor",
    "ProcessPoolExecutor",
    "WorkerLostError",
    "build_cases",
    "campaign_from_mapping",
    "load_campaign",
    "make_executor",
    "run_campaign",
    "run_pfdem_case",
]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"pfdem.campaigns.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'pfdem.campaigns' has no attribute {name!r}")
