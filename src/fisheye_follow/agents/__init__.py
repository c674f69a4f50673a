"""Agents: one interface (``reset``, ``step(observation) -> Command``) for every driver."""
