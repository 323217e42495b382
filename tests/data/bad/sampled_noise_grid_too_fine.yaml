# expect: sampled_noise_grid_too_fine.yaml:6:20: sampling.period: the noise grid of 1e-06 s asks for 1e+07 grid points over 10 s, more than the limit limits.max_grid_points = 2000000
name: sampled_noise_grid_too_fine
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
sampling: {period: 1.0e-6}
logging: {interval: 0.001}
sensors: {position: 0.1}
