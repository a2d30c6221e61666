"""Operator-side utilities that no role imports: exports, the renderer, model files, the
demo's seeds, and the test doubles the benchmarks (:mod:`lab.bench`) and the tests share.
Research (studies, benchmarks, reports) is :mod:`lab`."""
