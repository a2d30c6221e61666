"""The lab: offline research on run stores, apart from the product. The study, the
ablation, rejudge and the transfer predictor's fitting, the benchmarks (``bench/``) and
the figures and tables (``report/``), all behind one command, ``dualsim-lab <verb>``.
No role imports it (``tests/system/test_import_hygiene.py``); it imports the roles and
``tools`` (its doubles), and never writes to a store an evolver is serving."""
