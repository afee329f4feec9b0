"""The one progress bar of the long commands (a run's simulated time, a sweep's runs, a
workspace's positions): one line on stderr redrawn in place, only when enabled (on a terminal)."""

from __future__ import annotations

import sys


class ProgressBar:
    """``label [#####.....] text`` on stderr; the line ends when the work does, or at `finish`
    (after Ctrl-C or a failure). Disabled, it writes nothing."""

    width = 30

    def __init__(self, label: str, enabled: bool):
        self.label, self.enabled, self.open = label, enabled, False

    def draw(self, done: float, total: float, text: str) -> None:
        """The bar at ``done`` of ``total`` (in any unit), followed by ``text``."""
        if not self.enabled:
            return
        filled = max(0, min(self.width, int(self.width * done / total))) if total > 0 else self.width
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {text}")
        self.open = done < total
        if not self.open:
            sys.stderr.write("\n")
        sys.stderr.flush()

    def finish(self) -> None:
        """Ends the bar's line if it is still open."""
        if self.enabled and self.open:
            sys.stderr.write("\n")
            sys.stderr.flush()
            self.open = False
