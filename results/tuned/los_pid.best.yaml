controller: los_pid
set:
- controller.gains.Delta=5.252419959763205
- controller.gains.k_s=0.3266075965246369
- controller.gains.K_psi=0.4701407139091119
- controller.gains.k_a=0.6253131408754965
objective: pos_err_rms_after
best_objective: 2.4450400455742507
evaluations: 40
