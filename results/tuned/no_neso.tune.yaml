# yaml-language-server: $schema=../../schemas/tune.json
# auvctl tune results/tuned/no_neso.tune.yaml --out runs/tuned/no_neso   (see results/tuned/README.md)
controller: no_neso
scenarios: [../../scenarios/paper_case2.yaml, train_case2_b.yaml]
objective: pos_err_rms_after          # [m], mean over the two training scenarios
constraints: ["sat_frac_tau_r<=0.1"]  # tuning may not buy accuracy with a saturated rudder
budget: 40                            # parameter sets, the same for every controller
method: de
seed: 1
params:                               # the same 4 gains as neso_backstepping
  controller.gains.k1: "1:50:log"
  controller.gains.k2: "0.05:5:log"
  controller.gains.k4: "2:100:log"
  controller.gains.k5: "0.05:5:log"
