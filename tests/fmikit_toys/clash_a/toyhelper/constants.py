"""Gain of this build of toyhelper."""

GAIN = 1.0  # 1, build A
