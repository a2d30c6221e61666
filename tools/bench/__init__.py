"""The benchmarks behind ``make bench``: each prints ratios measured side by side in one
run, because these machines are shared and noisy."""
