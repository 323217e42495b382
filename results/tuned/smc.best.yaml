controller: smc
set:
- controller.gains.lam1=6.202410427253631
- controller.gains.lam2=0.46188029669030417
- controller.gains.kT=1.5565954746646606
- controller.gains.kr=1.3502603205234824
objective: pos_err_rms_after
best_objective: 2.7255923295132725
evaluations: 40
