"""The cable model: bending (Eq. 1-2), angle accumulation (Eq. 3), thresholds, wrist load."""
