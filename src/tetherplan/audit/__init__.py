"""The independent auditor: a plan recomputed from its joints alone (`tetherplan check`), and its static wrist load."""
