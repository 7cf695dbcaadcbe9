"""Viewing plans: the cell in a viser scene, a self-contained HTML animation and PNG plots."""
