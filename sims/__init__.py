"""Simulators: the engine adapters (``engines/``), the kick task written once over them
(``task/``), ``dualsim-worker`` that serves an evaluator over Zenoh, ``dualsim-eval`` and
``dualsim-demo`` from a shell, and the mock NAO (``mock_robot/``)."""
