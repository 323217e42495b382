# yaml-language-server: $schema=../../schemas/sweep.json
# Robustness of the four built-in controllers on the paper's Case 2: disturbance amplitudes on a
# grid, disturbance phases and the initial offset drawn at random. Run and summarise with:
#   auvctl sweep scenarios/sweeps/paper_case2_robustness.yaml
#   auvctl report runs/sweeps/paper_case2_robustness --by controller
# Results, and the command that made them: results/sweeps/README.md.
scenario: ../paper_case2.yaml
controllers: [neso_backstepping, no_neso, smc, los_pid]   # los_pid: the practitioner's baseline (not in the paper)

grid:                                        # a Cartesian product: 2 x 2 = 4 points
  disturbances.surge.1.amplitude: [0.3, 0.9]       # [N]   the surge sinusoid (paper: 0.3)
  disturbances.yaw.1.amplitude: [0.1, 0.3]         # [N m] the yaw sinusoid (paper: 0.1)

random:                                      # drawn per sample from the seed, the same for every point and controller
  disturbances.surge.1.phase: uniform(0, 6.283185307179586)   # [rad]
  disturbances.yaw.1.phase: uniform(0, 6.283185307179586)     # [rad]
  initial_state.x: uniform(-6, 2)                             # [m]  paper: -2
  initial_state.y: uniform(44, 52)                            # [m]  paper: 48
  initial_state.psi: normal(0, 0.2)                           # [rad] paper: 0

samples: 10
seed: 2023
set:
  - logging.interval=0.5                     # a sample every 0.5 s keeps the 160 logs small
transient: 20.0                              # [s] excluded from the '_after' metrics
run_timeout: 120.0                           # [s] per run
