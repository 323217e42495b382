controller: neso_backstepping
set:
- controller.gains.k1=11.537435154194304
- controller.gains.k2=2.377619352161535
- controller.gains.k4=36.79560162851443
- controller.gains.k5=0.6523471562094567
objective: pos_err_rms_after
best_objective: 2.8673173241561027
evaluations: 40
