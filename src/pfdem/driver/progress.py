"""The one progress helper: a tqdm bar over simulated time with an ETA.

tqdm is imported only for a bar that is shown (10-30 ms of a run's start otherwise spent on
its import and its version lookup)."""

from __future__ import annotations

import sys


class Progress:
    """Progress over simulated seconds; a no-op when disabled."""

    def __init__(self, total_s: float, start_s: float = 0.0, enabled: bool = True) -> None:
        self._bar = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(
                total=total_s,
                initial=start_s,
                unit="s(sim)",
                unit_scale=True,
                file=sys.stderr,
                bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s simulated [{elapsed}<{remaining}]",
                dynamic_ncols=True,
            )
        self._last = start_s

    def update(self, now_s: float) -> None:
        if self._bar is not None:
            self._bar.update(now_s - self._last)
            self._last = now_s

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
