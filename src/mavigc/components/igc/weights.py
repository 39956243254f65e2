"""H-infinity weights of the paper's architecture (Fig. "H-infinity control architecture").

W1: low-pass on the tracking error E = Y_r - Y1, Y1 = [h, x1]:   W1_i(s) = k1_i w1 / (s + w1)
W2: high-pass on the tracked outputs Y1:                          W2_i(s) = k2_i s / (s + w2)
W3: constant on the control U_I = [elevator cmd, rudder cmd, thrust]: diag(k3)
(Hu, Bohn and Lu 2000, the paper's ref. [jiankun], for the shapes.)
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["Weights", "weight_state_space"]


@dataclass(frozen=True)
class Weights:
    """Weight parameters. Gains in 1/(unit of the weighted signal); frequencies in rad/s."""

    w1_bandwidth: float = 0.5  # rad/s, low-pass corner of W1
    w1_gain: tuple = (1.0, 0.2)  # 1/m on (h error, x1 error)
    w2_corner: float = 20.0  # rad/s, high-pass corner of W2
    w2_gain: tuple = (0.2, 0.05)  # 1/m on (h, x1) above the corner
    w3_gain: tuple = (2.0, 2.0, 4.0)  # 1/rad, 1/rad, 1/N on (elevator, rudder, thrust)

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict) -> Weights:
        return cls(**{k: (tuple(v) if isinstance(v, list) else float(v)) for k, v in d.items()})


def weight_state_space(w: Weights):
    """Continuous realisations (A, B, C, D) of W1 (2 ch) and W2 (2 ch) as diagonal systems."""
    k1 = np.asarray(w.w1_gain, float)
    k2 = np.asarray(w.w2_gain, float)
    a1 = -w.w1_bandwidth * np.eye(2)
    b1 = w.w1_bandwidth * np.eye(2)
    c1 = np.diag(k1)
    d1 = np.zeros((2, 2))
    # k s/(s+a) = k - k a/(s+a)
    a2 = -w.w2_corner * np.eye(2)
    b2 = w.w2_corner * np.eye(2)
    c2 = -np.diag(k2)
    d2 = np.diag(k2)
    return (a1, b1, c1, d1), (a2, b2, c2, d2)
