"""Fitness functions: truth tables (XOR2, XOR3, any boolean function), vector agents, the game."""
