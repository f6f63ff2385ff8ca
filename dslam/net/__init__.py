"""Robots as separate processes over a real network: one robot's process, and a launcher for a team."""
