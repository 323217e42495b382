controller: no_neso
set:
- controller.gains.k1=32.13595595067733
- controller.gains.k2=2.7430907005812224
- controller.gains.k4=95.01990532037667
- controller.gains.k5=0.6383369503318915
objective: pos_err_rms_after
best_objective: 2.940830556957282
evaluations: 40
