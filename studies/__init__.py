"""Research studies of learning on noisy sensors (issue 15): what each asks, how to run it.

Each runs from the repository root; ``--help`` lists its options.

- ``noise_ladder``: does a learning run still apply, and how good is its gain, as the
  ``typical`` sensor noise grows (ideal, x 1/100, 1/10, 1)? The autopilot's and the plant's
  cores in one loop; its rows are in ``make report`` (no command line of its own).
- ``noise_ladder_services``: the same ladder through the real services over zenoh and
  MAVLink. ``python -m studies.noise_ladder_services --scales 0 0.01 0.1 1 --seeds 10``
- ``noise_limits``: what can three estimators (Algorithm 1, instrumental variables, a fitted
  model) learn from one noisy window on the linear plant?
  ``python -m studies.noise_limits --scale 0.01 --rms 3e-4 1e-3 --seeds 3``
- ``noise_crb``: what can any unbiased estimator learn from that window (the Cramer-Rao
  bound)? ``python -m studies.noise_crb --scale 0.01 0.1 --rms 1e-3 2e-3``
- ``oe_ladder``: the ladder for output error on two mirrored (antithetic) windows.
  ``python -m studies.oe_ladder --scales 0.01 0.1 --seeds 10``
- ``hold_wander``: how far does the hold alone move the dihedral on noisy sensors, and what
  does the hold's filter change? ``python -m studies.hold_wander [--transfer]``

Not installed with the project (the container images do not need it).
"""
