"""The paper's own figures (Sánchez, Wan, Harada 2020), printed beside ours."""

from __future__ import annotations

# The paper's figures (Sanchez, Wan, Harada 2020): Table 1 symbol and planning time in s,
# Table 2 mean cable torque [right, left] in N m from the real robot.
PAPER_TABLE1 = {
    "1": (("○", 82.65), ("×", 57.68)),
    "2": (("○", 87.57), ("×/*", 63.66)),
    "3": (("○", 80.19), ("*", 59.38)),
    "4": (("○", 85.40), ("○", 64.24)),
    "5": (("○", 80.80), ("×/*", 69.24)),
    "5,2": (("⊗", None), ("×/*", 67.63)),
    "1,3": (("○", 196.66), ("×", 76.91)),
    "4,3": (("○", 180.11), ("×/*", 84.52)),
}
PAPER_TABLE2 = {
    "1,3": ((0.25, 0.87), (0.84, 1.25)),
    "2": ((0.63, 0.75), (1.27, 1.57)),
    "3": ((0.69, 1.01), (1.66, 1.03)),
    "4,3": ((0.95, 0.68), (2.28, 2.43)),
    "5": ((0.83, 1.09), (1.41, 1.56)),
}
