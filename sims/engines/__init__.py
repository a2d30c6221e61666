"""Engine adapters: one per physics engine, each behind the named read-outs of
``sims.engines.base.Engine``; they know nothing of falls or fitness."""
