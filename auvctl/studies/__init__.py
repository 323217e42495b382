"""Many runs: executors (local processes, Dask), batch, comparison, sweeps, tuning."""
