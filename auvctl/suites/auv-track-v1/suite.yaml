# auv-track-v1: the AUV trajectory-tracking benchmark suite, version 1 (docs/suite.md).
# FROZEN: tests/test_suite.py pins a hash of every file in this folder; a change is a new version
# (a new folder auv-track-v2), never an edit here. A scorecard names the suite, version and hash it ran.
name: auv-track-v1
version: 1
transient: 20.0            # [s] excluded from the '_after' metrics (auvctl's default, DEFAULT_TRANSIENT)
quick_seeds: 3             # the quick tier: the first 3 seeds of each case (a deterministic case has one)

# The cost of one run: sum over terms of weight * metric / scale (dimensionless; lower is better).
# A failed run (diverged, nonfinite, timeout, ...) costs failure_cost, and its metrics are left out
# of the metric means (counted under failures). Adding a metric (e.g. a cross-track error) is one line
# here, in a new suite version.
cost:
  terms:
    pos_err_rms_after: {weight: 1.0, scale: 1.0}    # [m] RMS position error after the transient: 1 m costs 1
    pos_err_max_after: {weight: 0.25, scale: 1.0}   # [m] largest error after the transient: 4 m costs 1
    sat_frac_tau_r: {weight: 1.0, scale: 0.1}       # [-] fraction of the run with the yaw command saturated: 10 % costs 1
  failure_cost: 100.0

# Each case: its scenario (scenarios/ID.yaml), its seeds and its disturbance envelope: for seed s each
# key.path gets `seed` (s itself: a current's or a noise's seed) or a draw, uniform(a, b) or
# normal(mean, std), from numpy.random.default_rng([s, 0, crc32(key)]) (auvctl.studies.sweep.draw: sample 0
# of a sweep seeded s). Seeds 1-10; a case without an envelope is deterministic and has the one seed 0.
cases:
  - id: AUVT1-paper-circle-case1
    seeds: [0]
  - id: AUVT1-paper-lines-case2
    seeds: [0]
  - id: AUVT1-remus-circle-offsets
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    envelope:
      initial_state.x: uniform(-5.0, 1.0)      # [m] around the 2 m behind the start
      initial_state.y: uniform(-5.0, 1.0)      # [m]
      initial_state.psi: normal(0.0, 0.2)      # [rad]
  - id: AUVT1-remus-sine-offsets
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    envelope:
      initial_state.x: uniform(-5.0, 1.0)
      initial_state.y: uniform(-5.0, 1.0)
      initial_state.psi: normal(0.0, 0.2)
      disturbances.surge.1.phase: uniform(0.0, 6.283185307179586)   # [rad] the sinusoids' phases
      disturbances.yaw.1.phase: uniform(0.0, 6.283185307179586)
  - id: AUVT1-remus-lawnmower-gmcurrent
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    envelope:
      current.seed: seed                          # the current's realisation
      current.direction: uniform(0.0, 6.283185307179586)   # [rad] its initial direction
  - id: AUVT1-remus-line-steadycurrent
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    envelope:
      current.speed: uniform(0.1, 0.3)            # [m/s]
      current.direction: uniform(1.2, 1.95)       # [rad] across the path, +-21 deg around +y
      initial_state.y: uniform(-5.0, 1.0)
  - id: AUVT1-remus-line-pathchange
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    envelope:
      initial_state.x: uniform(-5.0, 1.0)
      initial_state.y: uniform(-5.0, 1.0)
      initial_state.psi: normal(0.0, 0.2)
  - id: AUVT1-remus-circle-noise
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    envelope:
      sensors.seed: seed                          # the noise's realisation
      initial_state.x: uniform(-5.0, 1.0)
      initial_state.y: uniform(-5.0, 1.0)
  - id: AUVT1-remus-circle-sampled10hz
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    envelope:
      initial_state.x: uniform(-5.0, 1.0)
      initial_state.y: uniform(-5.0, 1.0)
      initial_state.psi: normal(0.0, 0.2)
  - id: AUVT1-remus-circle-mismatch
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    envelope:
      initial_state.x: uniform(-5.0, 1.0)
      initial_state.y: uniform(-5.0, 1.0)
      initial_state.psi: normal(0.0, 0.2)
  - id: AUVT1-remus-turn-saturation
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    envelope:
      initial_state.x: uniform(-5.0, 1.0)
      initial_state.y: uniform(-5.0, 1.0)
      disturbances.surge.0.value: uniform(0.0, 0.4)   # [N] the steady surge disturbance
