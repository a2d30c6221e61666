"""Offline and cross-role tools that no role imports: reports and figures, exports, the
renderer, the benchmarks, and the test doubles the benchmarks and the tests share."""
