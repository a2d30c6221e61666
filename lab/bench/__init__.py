"""The benchmarks behind ``make bench``, run as ``dualsim-lab bench NAME``: each prints
ratios measured side by side in one run, because these machines are shared and noisy."""
