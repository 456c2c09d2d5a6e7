"""Cable-break detection: measured tension stays near zero while the model says the cable is taut.

Per cable, the detector compares the HAL's tension estimate (from motor current) with the tension
the model predicts for the current actuation. A cable is suspect while the model predicts at
least `min_predicted` N and the measurement is below `fraction` × the prediction (and below
`floor` N). A suspect cable that stays suspect for `debounce` s is flagged, latched, and named — one per
update, the one whose measurement falls furthest below its prediction (the others are judged again
once the model has the new break).
Updates are masked (suspicion reset) during the strike and wherever the model predicts slack.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class CableBreakDetector:
    n_cables: int
    min_predicted: float = 3.0  # N
    fraction: float = 0.25
    floor: float = 1.5  # N
    debounce: float = 0.2  # s
    flagged: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.suspect_since = np.full(self.n_cables, np.nan)

    def update(self, now: float, measured: np.ndarray, predicted: np.ndarray, masked: bool = False) -> list[int]:
        """Newly flagged cables (indices) after this update."""
        if masked:
            self.restart()
            return []
        suspect = (predicted >= self.min_predicted) & (measured < np.minimum(self.fraction * predicted, self.floor))
        self.suspect_since = np.where(suspect, np.where(np.isnan(self.suspect_since), now, self.suspect_since), np.nan)
        held = suspect & (now - np.nan_to_num(self.suspect_since, nan=now) >= self.debounce)
        held[self.flagged] = False
        if not held.any():
            return []
        # one cable at a time, the most evident: a break moves the load, so the others are judged
        # again against a prediction made with it broken
        cable = int(np.argmax(np.where(held, predicted - measured, -np.inf)))
        self.flagged.append(cable)
        return [cable]

    def restart(self) -> None:
        """Every suspicion forgotten: each debounce starts again at the next update (after a new
        break, the others are judged on the prediction made with it broken alone)."""
        self.suspect_since[:] = np.nan

    def clear(self, cable: int) -> None:
        if cable in self.flagged:
            self.flagged.remove(cable)
