"""Where evaluations run: the pool of workers found over Zenoh, and the local worker
processes an evolver starts for itself."""
