"""The kick task, engine-independent: fitness, what an episode records, the scenario it
runs in, the simulator settings it depends on, and the reality profiles."""
