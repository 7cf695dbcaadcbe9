"""Viewing plans: a self-contained HTML animation and PNG plots."""
