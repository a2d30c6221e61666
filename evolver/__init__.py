"""The headless evolver, and only it: the daemon (``cli``, ``daemon``), the run store, the
telemetry, the search (``search/``), the worker pool (``pool/``) and the gate service
(``gate/``). Reports, exports and benchmarks that read its store live in ``tools/``."""
