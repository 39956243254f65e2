"""argparse types shared by the `mav-igc` commands: one line naming the option."""

from __future__ import annotations

import argparse
import math

__all__ = ["finite_arg", "seed_arg", "MAX_SEED"]

#: numpy's legacy seeding and scipy.optimize take seeds in [0, 2^32)
MAX_SEED = 2**32 - 1


def finite_arg(name: str):
    """argparse type: a finite float, with an error naming the option."""
    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        return v
    return conv


def seed_arg(name: str, maximum: int = MAX_SEED):
    """argparse type: an integer seed in [0, maximum], with an error naming the option
    (refused at once, not after minutes of work by the generator that rejects it)."""
    def conv(text: str) -> int:
        try:
            v = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if not 0 <= v <= maximum:
            raise argparse.ArgumentTypeError(f"{name} must be in [0, {maximum}], got {v}")
        return v
    return conv
