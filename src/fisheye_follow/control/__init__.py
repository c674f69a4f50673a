"""Controllers: from a path or waypoints to steering and acceleration commands."""
