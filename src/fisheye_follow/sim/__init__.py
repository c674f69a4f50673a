"""Fisheye driving simulator: roads, vehicles, road users, dynamics, scenarios and the renderer."""
