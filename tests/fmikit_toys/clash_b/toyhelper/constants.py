"""Gain of this build of toyhelper."""

GAIN = 2.0  # 1, build B
