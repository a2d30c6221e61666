"""The gate as pure rules: its configuration and verdicts, the candidate life cycle, and
the execution tickets. The service that applies them lives in ``evolver.gate.service``."""
