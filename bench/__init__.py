"""Benchmarks with same-run baselines (``bench_*``), and the soak (``soak``: memory and steps
over one simulated hour). ``make bench`` (``python -m bench``) runs the benchmarks,
``make soak`` (``python -m bench.soak``) the soak. The harness they share with the tests is
``hfa_harness``; the noisy-sensor studies are in ``studies``, the paper report in ``report``.
"""
