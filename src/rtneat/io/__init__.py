"""Versioned JSON for genomes and checkpoints; never pickle."""
