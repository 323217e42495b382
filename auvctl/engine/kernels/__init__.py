"""Integrator loops over the closed loop, written in the subset numba compiles: fixed-step RK4
(``rk4``), ROS34PW2, an L-stable Rosenbrock-W method with step control for the stiff observer
(``rosenbrock``), sampled-data control (``sampled``: the controller every period, the plant on RK4
between), and the recorder of every logged signal (``record``); ``linalg`` holds their allocation-free
vector and LU helpers, ``stats`` the layout of the statistics array they share with the drivers.

The loops run every segment between breakpoints (joins, disturbance steps) and write the state at the
log times into ``X_log``. They take the closed loop as their first argument (``rhs``: a copy of
``auvctl.engine.closed_loop.closed_loop_rhs``, or ``controller`` and ``plant``, its two halves) and call it
on the grouped arrays ``params`` and ``work`` (``auvctl.engine.closed_loop.Params``, ``Work``); its
controller and plant ``auvctl.engine.bind.bind`` sets (compiled or plain Python): the same source is
therefore the compiled engine and its pure-Python reference, and the compiled loops, which name no
controller or plant, compile once for all of them.

The loops run in chunks: a call takes at most ``quota`` steps and returns, keeping where it is in
``stats`` (segment, steps taken in it, time, step size, next log sample); calling again with the
same arrays continues exactly where it stopped (the results do not depend on the chunking), until
``stats[DONE]`` is 1. Between chunks the caller reports progress and checks budgets and signals.
"""
