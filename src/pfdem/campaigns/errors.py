"""The campaigns' error type (below every campaigns module, so that all can raise it)."""

from __future__ import annotations


class CampaignError(ValueError):
    """A campaign file, its ``[cluster]`` table or a sweep option is malformed (CLI exit 2)."""
