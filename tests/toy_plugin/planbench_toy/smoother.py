"""A third-party smoother that behaves: Chaikin corner cutting, each round kept only where the referee's rule holds."""
from dataclasses import dataclass, field

import numpy as np

import planbench as pb


@dataclass(frozen=True)
class ChaikinParams:
    rounds: int = field(default=2, metadata={"doc": "corner-cutting rounds (each doubles the inner points)"})

    def __post_init__(self) -> None:
        if not 0 <= self.rounds <= 6:
            raise ValueError("rounds must lie in 0..6")


def _chaikin(points: np.ndarray) -> np.ndarray:
    """One round: each inner segment replaced by its 1/4 and 3/4 points; the two end points stay."""
    p, q = points[:-1], points[1:]
    cut = np.empty((2 * len(p), 2))
    cut[0::2], cut[1::2] = 0.75 * p + 0.25 * q, 0.25 * p + 0.75 * q
    return np.vstack([points[:1], cut[1:-1], points[-1:]])


class Chaikin(pb.Smoother):
    """Chaikin corner cutting for the problem's robot: a round is kept only when the whole curve fits."""

    name = "toy-chaikin"
    Params = ChaikinParams

    def smooth(self, path, problem):
        points = path.points
        for _ in range(self.params.rounds):
            if len(points) < 3:
                break
            finer = _chaikin(points)
            if not pb.fits(finer, problem):  # the referee's rule, robot radius included
                break
            points = finer
        return pb.Path(np.array(points))


@pb.hookimpl
def register_smoothers(register):
    register(Chaikin)
