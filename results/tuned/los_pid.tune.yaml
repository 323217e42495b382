# yaml-language-server: $schema=../../schemas/tune.json
# auvctl tune results/tuned/los_pid.tune.yaml --out runs/tuned/los_pid   (see results/tuned/README.md)
controller: los_pid
scenarios: [../../scenarios/paper_case2.yaml, train_case2_b.yaml]
objective: pos_err_rms_after          # [m], mean over the two training scenarios
constraints: ["sat_frac_tau_r<=0.1"]  # tuning may not buy accuracy with a saturated rudder
budget: 40                            # parameter sets, the same for every controller
method: de
seed: 1
params:                               # 4 gains, one per loop, as the others' (docs/controllers.md#los_pid)
  controller.gains.Delta: "1:25:log"  # [m] cross-track loop (pole U/Delta), default 5; as kr / k1
  controller.gains.k_s: "0.1:2:log"   # [m/s] along-track loop, default 0.5; U_ref + k_s <= 2.5 m/s = T_max/Xu
  controller.gains.K_psi: "0.05:2:log"  # [1/s] heading loop, default 0.3; below the yaw-rate loop's 16 1/s
  controller.gains.k_a: "0.2:10:log"  # [1/s] actuator tracking, default 2; the range of smc's kT
