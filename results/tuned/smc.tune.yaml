# yaml-language-server: $schema=../../schemas/tune.json
# auvctl tune results/tuned/smc.tune.yaml --out runs/tuned/smc   (see results/tuned/README.md)
controller: smc
scenarios: [../../scenarios/paper_case2.yaml, train_case2_b.yaml]
objective: pos_err_rms_after          # [m], mean over the two training scenarios
constraints: ["sat_frac_tau_r<=0.1"]  # tuning may not buy accuracy with a saturated rudder
budget: 40                            # parameter sets, the same for every controller
method: de
seed: 1
params:                               # 4 gains: reaching laws, actuator tracking, course gain
  controller.gains.lam1: "0.1:10:log"
  controller.gains.lam2: "0.1:10:log"
  controller.gains.kT: "0.2:10:log"
  controller.gains.kr: "0.1:3:log"
