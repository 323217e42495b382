# expect: sampling_substeps_too_many.yaml:6:36: sampling.substeps: 10000 substeps per period of 0.01 s asks for 1e+07 forward-Euler steps over 10 s, more than the limit limits.max_implied_steps = 1000000
name: sampling_substeps_too_many
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
sampling: {period: 0.01, substeps: 10000}
limits: {max_implied_steps: 1000000}
