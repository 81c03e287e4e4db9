"""Benchmarks with same-run baselines. Run them all with ``make bench`` (``python -m bench``)."""
