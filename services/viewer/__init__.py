"""The viewer: what the robot thinks, live in Foxglove and in recordings Foxglove opens."""
