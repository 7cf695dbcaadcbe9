"""The files everything reads and writes: YAML and JSON schemas, whole-file writes and digests, the on-disk cache."""
