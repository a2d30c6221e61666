"""Everything on the bus: the MessagePack codec, every Zenoh key expression, and the
typed messages of each protocol (evaluation, telemetry, the gate, the bridge)."""
